// Hand-made glTF 2.0 binaries with embedded PNG textures, as scans' render meshes are (MP3D's
// and HM3D's <id>.glb): the tests' fixtures for render_mesh.h and the renderer. Header-only;
// a test using it links OpenCV (imgcodecs) and nlohmann_json.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace onav::test {

// One primitive: positions in the file's own frame, texture coordinates in glTF's convention
// ((0, 0) the image's top left), the embedded image it samples (-1: no material).
struct GlbPrimitive {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector2f> uvs;
  std::vector<uint32_t> indices;
  int image = -1;
};

// An RGB image, rows top to bottom, as PNG bytes.
inline std::string png_of(int width, int height, const std::vector<uint8_t>& rgb) {
  cv::Mat image(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const uint8_t* p = &rgb[3 * (static_cast<size_t>(r) * static_cast<size_t>(width) + static_cast<size_t>(c))];
      image.at<cv::Vec3b>(r, c) = cv::Vec3b(p[2], p[1], p[0]);
    }
  }
  std::vector<uint8_t> bytes;
  cv::imencode(".png", image, bytes);
  return std::string(bytes.begin(), bytes.end());
}

// The .glb bytes: one mesh per primitive, each under its own node; one material and texture
// per image (`images` are PNG or JPEG bytes).
inline std::string textured_glb(const std::vector<GlbPrimitive>& primitives,
                                const std::vector<std::string>& images) {
  using nlohmann::json;
  std::string bin;
  json views = json::array(), accessors = json::array(), meshes = json::array(), nodes = json::array();
  auto add_view = [&](const void* data, size_t bytes) {
    while (bin.size() % 4) bin.push_back('\0');
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
    bin.append(static_cast<const char*>(data), bytes);
    return views.size() - 1;
  };
  for (const GlbPrimitive& p : primitives) {
    Eigen::Vector3f lo = p.positions.front(), hi = p.positions.front();
    for (const Eigen::Vector3f& v : p.positions) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    accessors.push_back({{"bufferView", add_view(p.positions.data(), p.positions.size() * 12)},
                         {"componentType", 5126}, {"count", p.positions.size()}, {"type", "VEC3"},
                         {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}});
    json attributes = {{"POSITION", accessors.size() - 1}};
    if (!p.uvs.empty()) {
      accessors.push_back({{"bufferView", add_view(p.uvs.data(), p.uvs.size() * 8)},
                           {"componentType", 5126}, {"count", p.uvs.size()}, {"type", "VEC2"}});
      attributes["TEXCOORD_0"] = accessors.size() - 1;
    }
    accessors.push_back({{"bufferView", add_view(p.indices.data(), p.indices.size() * 4)},
                         {"componentType", 5125}, {"count", p.indices.size()}, {"type", "SCALAR"}});
    json primitive = {{"attributes", attributes}, {"indices", accessors.size() - 1}};
    if (p.image >= 0) primitive["material"] = p.image;
    meshes.push_back({{"primitives", json::array({primitive})}});
    nodes.push_back({{"mesh", meshes.size() - 1}});
  }
  json image_list = json::array(), textures = json::array(), materials = json::array();
  for (size_t i = 0; i < images.size(); ++i) {
    const bool png = images[i].size() > 4 && images[i].compare(1, 3, "PNG") == 0;
    image_list.push_back({{"bufferView", add_view(images[i].data(), images[i].size())},
                          {"mimeType", png ? "image/png" : "image/jpeg"}});
    textures.push_back({{"source", i}, {"sampler", 0}});
    materials.push_back({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", i}}}}}});
  }
  while (bin.size() % 4) bin.push_back('\0');
  json root = {{"asset", {{"version", "2.0"}}}, {"scene", 0}, {"buffers", {{{"byteLength", bin.size()}}}},
               {"bufferViews", views}, {"accessors", accessors}, {"meshes", meshes}, {"nodes", nodes}};
  json scene_nodes = json::array();
  for (size_t i = 0; i < nodes.size(); ++i) scene_nodes.push_back(i);
  root["scenes"] = json::array({{{"nodes", scene_nodes}}});
  if (!images.empty()) {
    root["images"] = image_list;
    root["textures"] = textures;
    root["samplers"] = json::array({json::object()});
    root["materials"] = materials;
  }
  std::string text = root.dump();
  while (text.size() % 4) text.push_back(' ');
  std::string glb;
  auto put = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  put(0x46546C67);  // "glTF"
  put(2);
  put(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  put(static_cast<uint32_t>(text.size()));
  put(0x4E4F534A);  // "JSON"
  glb += text;
  put(static_cast<uint32_t>(bin.size()));
  put(0x004E4942);  // "BIN\0"
  glb += bin;
  return glb;
}

}  // namespace onav::test
