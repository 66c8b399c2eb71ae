#include "server/sim/mp3d.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/ply.h"
#include "server/sim/render_mesh.h"

namespace onav::sim {

namespace {

namespace fs = std::filesystem;

// The instance of the faces whose object id is negative or names no object of the .house file.
// Habitat packed object ids into 16 bits, where -1 became 65535: this is the id its semantic
// sensor showed for those faces. .house object indices must stay below it.
constexpr InstanceId kUnlabeledId = 65535;

// Region label codes (niessner/Matterport data_organization.md), named as habitat-sim named
// them. '-' is "no label" (an empty type).
struct RegionLabel {
  char code;
  std::string_view name;
};
// clang-format off
constexpr RegionLabel kRegionLabels[] = {
    {'a', "bathroom"},     {'b', "bedroom"},        {'c', "closet"},
    {'d', "dining room"},  {'e', "entryway/foyer/lobby"},
    {'f', "familyroom/lounge"},                     {'g', "garage"},
    {'h', "hallway"},      {'i', "library"},        {'j', "laundryroom/mudroom"},
    {'k', "kitchen"},      {'l', "living room"},    {'m', "meetingroom/conferenceroom"},
    {'n', "lounge"},       {'o', "office"},         {'p', "porch/terrace/deck"},
    {'r', "rec/game"},     {'s', "stairs"},         {'t', "toilet"},
    {'u', "utilityroom/toolroom"},                  {'v', "tv"},
    {'w', "workout/gym/exercise"},                  {'x', "outdoor"},
    {'y', "balcony"},      {'z', "other room"},     {'B', "bar"},
    {'C', "classroom"},    {'D', "dining booth"},   {'S', "spa/sauna"},
    {'Z', "junk"}};
// clang-format on

// The field counts of the records onav reads (record letter included), as the MP3D writer
// (mpview's MPHouse::WriteAsciiFile) writes them. H, P, S, V, I and E records are skipped.
struct RecordLayout {
  char record;
  size_t fields;
};
constexpr RecordLayout kRecordLayouts[] = {{'L', 18}, {'R', 20}, {'C', 11}, {'O', 24}};
constexpr std::string_view kSkippedRecords = "HPSVIE";

// MP3D is z-up, onav y-up: (x, y, z) -> (x, z, -y).
Eigen::Vector3f to_y_up(const Eigen::Vector3f& p) { return {p.x(), p.z(), -p.y()}; }

Eigen::AlignedBox3f box_to_y_up(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Eigen::AlignedBox3f box;
  box.extend(to_y_up(lo));
  box.extend(to_y_up(hi));
  return box;
}

// ---------------------------------------------------------------------------------------------
// the .house file

struct HouseLevel {
  Eigen::Vector3f lo, hi;  // z-up
};
struct HouseRegion {
  int index = 0;
  int level = -1;  // -1: none
  std::string type;
  Eigen::Vector3f lo, hi;  // z-up
  int line = 0;
};
struct HouseCategory {
  std::string raw_name;
  int mpcat40 = 0;
};
struct HouseObject {
  int index = 0;
  int region = -1;    // -1: none
  int category = -1;  // -1: none
  int line = 0;
};
struct House {
  std::vector<HouseLevel> levels;
  std::vector<HouseRegion> regions;
  std::vector<HouseCategory> categories;
  std::vector<HouseObject> objects;
};

// The fields of one .house line and errors that name the file and line.
class HouseLine {
 public:
  HouseLine(const std::string& file, int line_no, std::vector<std::string_view> fields)
      : file_(file), line_no_(line_no), fields_(std::move(fields)) {}

  size_t size() const { return fields_.size(); }
  std::string_view operator[](size_t i) const { return fields_[i]; }

  Error error(const std::string& what) const {
    return Error(file_ + ": line " + std::to_string(line_no_) + ": " + what);
  }

  int to_int(size_t i) const {
    int v = 0;
    const std::string_view f = fields_[i];
    const auto [ptr, err] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (err != std::errc() || ptr != f.data() + f.size()) {
      throw error(std::string(1, fields_[0][0]) + " record field " + std::to_string(i) + " '" +
                  std::string(f) + "' is not an integer");
    }
    return v;
  }

  float to_float(size_t i) const {
    float v = 0;
    const std::string_view f = fields_[i];
    const auto [ptr, err] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (err != std::errc() || ptr != f.data() + f.size() || !std::isfinite(v)) {
      throw error(std::string(1, fields_[0][0]) + " record field " + std::to_string(i) + " '" +
                  std::string(f) + "' is not a finite number");
    }
    return v;
  }

  Eigen::Vector3f to_vec3(size_t i) const {
    return {to_float(i), to_float(i + 1), to_float(i + 2)};
  }

 private:
  const std::string& file_;
  int line_no_;
  std::vector<std::string_view> fields_;
};

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) out.push_back(line.substr(begin, i - begin));
  }
  return out;
}

House read_house(const fs::path& path) {
  const std::string file = path.string();
  if (!detail::is_file(path)) throw Error(file + ": no such file");
  std::ifstream in(path);
  if (!in) throw Error(file + ": cannot be opened");

  // the version line
  std::string text;
  std::getline(in, text);
  if (!text.empty() && text.back() == '\r') text.pop_back();
  if (text != "ASCII 1.1") {
    throw Error(file + ": line 1: expected the header 'ASCII 1.1', found '" + text.substr(0, 40) +
                "'");
  }

  // the records, each checked against its layout; indices resolved once all are read
  House house;
  int line_no = 1;
  std::unordered_map<int, size_t> object_at;
  while (std::getline(in, text)) {
    ++line_no;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const std::vector<std::string_view> fields = split_fields(text);
    if (fields.empty()) continue;
    const HouseLine line(file, line_no, fields);
    const std::string_view rec = fields[0];
    if (rec.size() == 1 && kSkippedRecords.find(rec[0]) != std::string_view::npos) continue;
    const RecordLayout* layout = nullptr;
    for (const RecordLayout& l : kRecordLayouts) {
      if (rec.size() == 1 && rec[0] == l.record) layout = &l;
    }
    if (!layout) throw line.error("unknown record type '" + std::string(rec.substr(0, 20)) + "'");
    if (fields.size() != layout->fields) {
      throw line.error(std::string(rec) + " record has " + std::to_string(fields.size()) +
                       " fields, expected " + std::to_string(layout->fields));
    }
    // habitat looks levels, regions and categories up by their position in the file, the
    // writer numbers them by it: the two must agree
    auto check_position = [&](size_t position, const char* what) {
      const int index = line.to_int(1);
      if (index != static_cast<int>(position)) {
        throw line.error(std::string(what) + " index " + std::to_string(index) + " but it is " +
                         what + " " + std::to_string(position) + " of the file");
      }
    };

    switch (rec[0]) {
      case 'L': {
        // L level_index #regions label  px py pz  xlo ylo zlo xhi yhi zhi  0 0 0 0 0
        check_position(house.levels.size(), "level");
        house.levels.push_back({line.to_vec3(7), line.to_vec3(10)});
        break;
      }
      case 'R': {
        // R region_index level_index 0 0 label  px py pz  xlo ylo zlo xhi yhi zhi  height  0 0 0 0
        check_position(house.regions.size(), "region");
        HouseRegion r;
        r.index = line.to_int(1);
        r.level = line.to_int(2);
        const std::string_view label = line[5];
        if (label != "-") {
          for (const RegionLabel& rl : kRegionLabels) {
            if (label.size() == 1 && label[0] == rl.code) r.type = std::string(rl.name);
          }
          if (r.type.empty()) throw line.error("unknown region label '" + std::string(label) + "'");
        }
        r.lo = line.to_vec3(9);
        r.hi = line.to_vec3(12);
        r.line = line_no;
        house.regions.push_back(std::move(r));
        break;
      }
      case 'C': {
        // C category_index label_id label_name mpcat40_id mpcat40_name 0 0 0 0 0
        check_position(house.categories.size(), "category");
        HouseCategory c;
        line.to_int(2);
        c.raw_name = line[3] == "-" ? std::string() : std::string(line[3]);
        std::replace(c.raw_name.begin(), c.raw_name.end(), '#', ' ');
        c.mpcat40 = line.to_int(4);
        if (c.mpcat40 < 0 || c.mpcat40 >= kNumMpcat40) {
          throw line.error("mpcat40 index " + std::to_string(c.mpcat40) + " is outside 0.." +
                           std::to_string(kNumMpcat40 - 1));
        }
        house.categories.push_back(std::move(c));
        break;
      }
      case 'O': {
        // O object_index region_index category_index px py pz a0 a1 r  0 0 0 0 0 0 0 0
        HouseObject o;
        o.index = line.to_int(1);
        o.region = line.to_int(2);
        o.category = line.to_int(3);
        for (size_t i = 4; i < 16; ++i) line.to_float(i);
        if (o.index < 0 || o.index >= static_cast<int>(kUnlabeledId)) {
          throw line.error("object index " + std::to_string(o.index) + " is outside 0.." +
                           std::to_string(kUnlabeledId - 1) +
                           " (id images hold 16 bits and 65535 marks unlabeled faces)");
        }
        if (!object_at.emplace(o.index, house.objects.size()).second) {
          throw line.error("object " + std::to_string(o.index) + " appears twice");
        }
        o.line = line_no;
        house.objects.push_back(o);
        break;
      }
      default:
        ONAV_CHECK(false);
    }
  }
  if (in.bad()) throw Error(file + ": read error");

  // every reference names a record that exists
  auto at_line = [&](int line) { return file + ": line " + std::to_string(line) + ": "; };
  for (const HouseRegion& r : house.regions) {
    if (r.level < -1 || r.level >= static_cast<int>(house.levels.size())) {
      throw Error(at_line(r.line) + "region " + std::to_string(r.index) + " is on level " +
                  std::to_string(r.level) + " but the file has " +
                  std::to_string(house.levels.size()) + " levels");
    }
  }
  for (const HouseObject& o : house.objects) {
    if (o.region < -1 || o.region >= static_cast<int>(house.regions.size())) {
      throw Error(at_line(o.line) + "object " + std::to_string(o.index) + " is in region " +
                  std::to_string(o.region) + " but the file has " +
                  std::to_string(house.regions.size()) + " regions");
    }
    if (o.category < -1 || o.category >= static_cast<int>(house.categories.size())) {
      throw Error(at_line(o.line) + "object " + std::to_string(o.index) + " has category " +
                  std::to_string(o.category) + " but the file has " +
                  std::to_string(house.categories.size()) + " categories");
    }
  }
  return house;
}

// ---------------------------------------------------------------------------------------------
// the _semantic.ply file

struct SemanticPly {
  detail::TriangleSoup soup;        // y-up; slots not yet assigned
  std::vector<int64_t> object_ids;  // (ntri) the face's object_id
};

SemanticPly read_semantic_ply(const fs::path& path) {
  const std::string file = path.string();
  const ply::Reader reader(path);
  const ply::Element* vertex = reader.element("vertex");
  const ply::Element* face = reader.element("face");
  if (!vertex) throw Error(file + ": no 'vertex' element");
  if (!face) throw Error(file + ": no 'face' element");

  // what to pull out: positions, normals and colours when present, faces and their objects
  std::vector<float> x, y, z, nx, ny, nz, red, green, blue;
  std::vector<int64_t> corners, object_ids;
  std::vector<uint32_t> face_sizes;
  const bool has_normals =
      vertex->find("nx") >= 0 && vertex->find("ny") >= 0 && vertex->find("nz") >= 0;
  const bool has_colors =
      vertex->find("red") >= 0 && vertex->find("green") >= 0 && vertex->find("blue") >= 0;
  const std::string_view indices_name =
      face->find("vertex_indices") >= 0 ? "vertex_indices" : "vertex_index";
  std::vector<ply::Request> requests = {{"vertex", "x", &x},
                                        {"vertex", "y", &y},
                                        {"vertex", "z", &z},
                                        {"face", indices_name, nullptr, &corners, &face_sizes},
                                        {"face", "object_id", nullptr, &object_ids}};
  if (has_normals) {
    requests.push_back({"vertex", "nx", &nx});
    requests.push_back({"vertex", "ny", &ny});
    requests.push_back({"vertex", "nz", &nz});
  }
  if (has_colors) {
    requests.push_back({"vertex", "red", &red});
    requests.push_back({"vertex", "green", &green});
    requests.push_back({"vertex", "blue", &blue});
  }
  if (face->find(indices_name) >= 0 &&
      !face->properties[static_cast<size_t>(face->find(indices_name))].is_list) {
    throw Error(file + ": face property '" + std::string(indices_name) + "' is not a list");
  }
  if (face->find("object_id") >= 0 &&
      face->properties[static_cast<size_t>(face->find("object_id"))].is_list) {
    throw Error(file + ": face property 'object_id' is a list, expected one integer per face");
  }
  reader.read(requests);

  // vertices, rotated to y-up; colours of float type are in 0..1
  SemanticPly out;
  detail::TriangleSoup& soup = out.soup;
  const size_t nvert = x.size();
  soup.positions.resize(nvert);
  for (size_t v = 0; v < nvert; ++v) {
    soup.positions[v] = to_y_up({x[v], y[v], z[v]});
    if (!soup.positions[v].allFinite()) {
      throw Error(file + ": vertex " + std::to_string(v) + " is not finite");
    }
  }
  if (has_normals) {
    soup.normals.resize(nvert);
    for (size_t v = 0; v < nvert; ++v) {
      Eigen::Vector3f n = to_y_up({nx[v], ny[v], nz[v]});
      const float len = n.norm();
      soup.normals[v] =
          len > 0 && std::isfinite(len) ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
    }
  }
  if (has_colors) {
    const auto type_of = [&](std::string_view name) {
      return vertex->properties[static_cast<size_t>(vertex->find(name))].type;
    };
    const bool unit =
        type_of("red") == ply::Type::kFloat32 || type_of("red") == ply::Type::kFloat64;
    soup.colors.resize(nvert);
    for (size_t v = 0; v < nvert; ++v) {
      soup.colors[v] = Color3(detail::to_channel(red[v], unit), detail::to_channel(green[v], unit),
                              detail::to_channel(blue[v], unit));
    }
  }

  // faces: polygons fanned into triangles, every corner checked against the vertex count
  size_t offset = 0;
  soup.indices.reserve(corners.size());
  out.object_ids.reserve(face_sizes.size());
  for (size_t f = 0; f < face_sizes.size(); ++f) {
    const uint32_t n = face_sizes[f];
    if (n < 3) {
      throw Error(file + ": face " + std::to_string(f) + " has " + std::to_string(n) +
                  " vertices, fewer than a triangle's 3");
    }
    for (uint32_t k = 0; k < n; ++k) {
      const int64_t v = corners[offset + k];
      if (v < 0 || static_cast<uint64_t>(v) >= nvert) {
        throw Error(file + ": face " + std::to_string(f) + " has vertex index " +
                    std::to_string(v) + " but the file has " + std::to_string(nvert) + " vertices");
      }
    }
    for (uint32_t k = 1; k + 1 < n; ++k) {
      soup.indices.push_back(static_cast<uint32_t>(corners[offset]));
      soup.indices.push_back(static_cast<uint32_t>(corners[offset + k]));
      soup.indices.push_back(static_cast<uint32_t>(corners[offset + k + 1]));
      out.object_ids.push_back(object_ids[f]);
    }
    offset += n;
  }
  return out;
}

}  // namespace

bool is_mp3d_scene(const fs::path& glb) {
  const std::string id = glb.stem().string();
  return detail::is_file(glb.parent_path() / (id + ".house")) &&
         detail::is_file(glb.parent_path() / (id + "_semantic.ply"));
}

SceneData load_mp3d(const fs::path& glb) {
  const std::string id = glb.stem().string();
  const fs::path dir = glb.parent_path();
  if (!detail::is_file(glb)) throw Error(glb.string() + ": no such file");
  const House house = read_house(dir / (id + ".house"));
  SemanticPly ply = read_semantic_ply(dir / (id + "_semantic.ply"));
  // the render mesh, z-up like the semantic mesh
  Eigen::Matrix3f y_up;
  y_up << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  RenderMesh render = read_render_mesh(glb, y_up);

  // the objects that own faces, in id order, then one instance for all other faces
  std::vector<int> object_of_id(kUnlabeledId, -1);
  for (size_t i = 0; i < house.objects.size(); ++i) {
    object_of_id[static_cast<size_t>(house.objects[i].index)] = static_cast<int>(i);
  }
  auto is_known = [&](int64_t oid) {
    return oid >= 0 && oid < static_cast<int64_t>(kUnlabeledId) &&
           object_of_id[static_cast<size_t>(oid)] >= 0;
  };
  std::vector<char> present(kUnlabeledId, 0);
  bool any_unlabeled = false;
  for (int64_t oid : ply.object_ids) {
    if (is_known(oid)) {
      present[static_cast<size_t>(oid)] = 1;
    } else {
      any_unlabeled = true;
    }
  }
  std::vector<uint32_t> slot_of_id(kUnlabeledId, 0);
  std::vector<InstanceId> ids;
  for (InstanceId i = 0; i < kUnlabeledId; ++i) {
    if (!present[i]) continue;
    slot_of_id[i] = static_cast<uint32_t>(ids.size());
    ids.push_back(i);
  }
  const auto unlabeled_slot = static_cast<uint32_t>(ids.size());
  if (any_unlabeled) ids.push_back(kUnlabeledId);
  ply.soup.slots.resize(ply.object_ids.size());
  for (size_t t = 0; t < ply.object_ids.size(); ++t) {
    const int64_t oid = ply.object_ids[t];
    ply.soup.slots[t] = is_known(oid) ? slot_of_id[static_cast<size_t>(oid)] : unlabeled_slot;
  }

  SceneData data;
  data.name = id;
  data.closed_geometry = false;
  data.render_meshes = std::move(render.meshes);
  data.textures = std::move(render.textures);

  // levels and rooms; regions on no level are no room
  for (const HouseLevel& l : house.levels) {
    Level level;
    level.floor_y = std::min(l.lo.z(), l.hi.z());
    level.ceiling_y = std::max(l.lo.z(), l.hi.z());
    level.bounds = box_to_y_up(l.lo, l.hi);
    data.levels.push_back(level);
  }
  std::vector<int> room_of_region(house.regions.size(), -1);
  for (size_t r = 0; r < house.regions.size(); ++r) {
    const HouseRegion& hr = house.regions[r];
    if (hr.level < 0) continue;
    room_of_region[r] = static_cast<int>(data.rooms.size());
    data.rooms.push_back({hr.type, hr.level, box_to_y_up(hr.lo, hr.hi)});
  }

  // instances, named as habitat-sim named MP3D objects: "<level>_<region>_<object>"
  data.meshes = detail::split_by_slot(ply.soup, ids.size());
  data.instances.resize(ids.size());
  for (size_t s = 0; s < ids.size(); ++s) {
    Instance& inst = data.instances[s];
    inst.id = ids[s];
    inst.bounds = detail::bounds_of(data.meshes[s]);
    if (ids[s] == kUnlabeledId) {
      inst.mpcat40 = mpcat40::kUnlabeled;
      inst.name = "unlabeled";
    } else {
      const HouseObject& o = house.objects[static_cast<size_t>(object_of_id[ids[s]])];
      if (o.category >= 0) {
        const HouseCategory& c = house.categories[static_cast<size_t>(o.category)];
        inst.mpcat40 = c.mpcat40;
        inst.raw_category = c.raw_name;
      } else {
        inst.mpcat40 = mpcat40::kUnlabeled;
      }
      std::string region_id;
      if (o.region >= 0) {
        const HouseRegion& hr = house.regions[static_cast<size_t>(o.region)];
        region_id = (hr.level >= 0 ? std::to_string(hr.level) : std::string()) + "_" +
                    std::to_string(hr.index);
        inst.level = hr.level;
        inst.room = room_of_region[static_cast<size_t>(o.region)];
      }
      inst.name = region_id + "_" + std::to_string(o.index);
    }
    inst.goal_category = goal_category_of_mpcat40(inst.mpcat40);
  }
  return data;
}

}  // namespace onav::sim
