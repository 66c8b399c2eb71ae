#include "server/sim/render_mesh.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <assimp/Importer.hpp>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "common/check.h"
#include "server/sim/ply.h"

namespace onav::sim {

namespace fs = std::filesystem;

namespace {

// an OpenCV image (any depth, 1, 3 or 4 channels) as 8-bit RGB
Texture to_texture(const cv::Mat& image) {
  cv::Mat rgb;
  switch (image.channels()) {
    case 1: cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB); break;
    case 4: cv::cvtColor(image, rgb, cv::COLOR_BGRA2RGB); break;
    default: cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB); break;
  }
  if (rgb.depth() != CV_8U) rgb.convertTo(rgb, CV_8U, rgb.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  Texture t;
  t.width = rgb.cols;
  t.height = rgb.rows;
  t.rgb.resize(static_cast<size_t>(rgb.cols) * static_cast<size_t>(rgb.rows) * 3);
  for (int r = 0; r < rgb.rows; ++r) {
    std::copy_n(rgb.ptr<uint8_t>(r), static_cast<size_t>(rgb.cols) * 3,
                t.rgb.data() + static_cast<size_t>(r) * static_cast<size_t>(rgb.cols) * 3);
  }
  return t;
}

// the texture a material path names: embedded ("*0", or by name) or a file beside the glb
Texture decode(const aiScene& scene, const std::string& name, const fs::path& glb) {
  const std::string what = glb.string() + ": texture '" + name + "'";
  if (const aiTexture* tex = scene.GetEmbeddedTexture(name.c_str())) {
    if (tex->mHeight == 0) {
      // compressed: mWidth bytes of an image file
      const cv::Mat bytes(1, static_cast<int>(tex->mWidth), CV_8U,
                          const_cast<aiTexel*>(tex->pcData));
      const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
      if (image.empty()) {
        throw Error(what + " (" + std::string(tex->achFormatHint) + ", " +
                    std::to_string(tex->mWidth) + " bytes) cannot be decoded by OpenCV");
      }
      return to_texture(image);
    }
    // uncompressed BGRA texels
    cv::Mat bgra(static_cast<int>(tex->mHeight), static_cast<int>(tex->mWidth), CV_8UC4,
                 const_cast<aiTexel*>(tex->pcData));
    return to_texture(bgra);
  }
  const fs::path file = glb.parent_path() / name;
  if (!detail::is_file(file)) throw Error(what + ": no such embedded texture or file " + file.string());
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) throw Error(what + ": OpenCV cannot decode " + file.string());
  return to_texture(image);
}

}  // namespace

RenderMesh read_render_mesh(const fs::path& glb, const Eigen::Matrix3f& to_world) {
  const std::string file = glb.string();
  if (!detail::is_file(glb)) throw Error(file + ": no such file");
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      file, aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_PreTransformVertices |
                aiProcess_ValidateDataStructure);
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    throw Error(file + ": assimp cannot read it: " + importer.GetErrorString());
  }

  RenderMesh out;
  std::map<std::string, int> texture_of_name;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* m = scene->mMeshes[mi];
    if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || m->mNumFaces == 0) continue;
    TexturedMesh& t = out.meshes.emplace_back();
    // the base-colour texture: assimp files glTF's baseColorTexture as diffuse (and as base
    // colour in later versions)
    if (m->mMaterialIndex < scene->mNumMaterials) {
      const aiMaterial* mat = scene->mMaterials[m->mMaterialIndex];
      aiString path;
      if (mat->GetTexture(aiTextureType_DIFFUSE, 0, &path) == AI_SUCCESS ||
          mat->GetTexture(aiTextureType_BASE_COLOR, 0, &path) == AI_SUCCESS) {
        const std::string name = path.C_Str();
        auto it = texture_of_name.find(name);
        if (it == texture_of_name.end()) {
          out.textures.push_back(decode(*scene, name, glb));
          it = texture_of_name.emplace(name, static_cast<int>(out.textures.size()) - 1).first;
        }
        t.texture = it->second;
      }
    }
    if (t.texture >= 0 && !m->HasTextureCoords(0)) {
      throw Error(file + ": mesh " + std::to_string(mi) + " ('" + std::string(m->mName.C_Str()) +
                  "') samples a texture but has no texture coordinates (TEXCOORD_0)");
    }
    const unsigned n = m->mNumVertices;
    t.positions.resize(n);
    for (unsigned v = 0; v < n; ++v) {
      t.positions[v] = to_world * Eigen::Vector3f(m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z);
    }
    if (t.texture >= 0) {
      // assimp turns glTF's v (down from the image's top) into OpenGL's (up from its bottom)
      t.uvs.resize(n);
      for (unsigned v = 0; v < n; ++v) {
        t.uvs[v] = Eigen::Vector2f(m->mTextureCoords[0][v].x, 1.0f - m->mTextureCoords[0][v].y);
      }
    } else if (m->HasVertexColors(0)) {
      t.colors.resize(n);
      for (unsigned v = 0; v < n; ++v) {
        const aiColor4D& c = m->mColors[0][v];
        auto byte = [](float x) { return static_cast<uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f)); };
        t.colors[v] = Color3(byte(c.r), byte(c.g), byte(c.b));
      }
    }
    t.indices.reserve(3 * static_cast<size_t>(m->mNumFaces));
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;
      t.indices.insert(t.indices.end(), face.mIndices, face.mIndices + 3);
    }
  }
  if (out.meshes.empty()) throw Error(file + ": no triangles");
  return out;
}

}  // namespace onav::sim
