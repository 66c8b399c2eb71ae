#include "server/sim/hm3d.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/ply.h"
#include "server/sim/render_mesh.h"
#include "server/sim/shading.h"

namespace onav::sim {

namespace {

namespace fs = std::filesystem;

// The instance of the faces whose colour no line of the .semantic.txt file names; the same id
// as MP3D's unlabeled faces (mp3d.cpp). Annotation ids must stay below it.
constexpr InstanceId kUnlabeledId = 65535;

constexpr std::string_view kHeader = "HM3D Semantic Annotations";

// HM3D's raw category names (normalised: lower case, '_' and '-' as spaces) mapped to mpcat40.
// A name not listed is looked up as an mpcat40 name, then by its last word ("kitchen cabinet"
// -> "cabinet"), and is misc when all of that fails.
struct RawCategory {
  std::string_view name;
  int mpcat40;
};
// clang-format off
constexpr RawCategory kRawCategories[] = {
    // structure
    {"wall", mpcat40::kWall}, {"baseboard", mpcat40::kWall}, {"wallpaper", mpcat40::kWall},
    {"paneling", mpcat40::kWall}, {"wall panel", mpcat40::kWall},
    {"floor", mpcat40::kFloor}, {"rug", mpcat40::kFloor}, {"carpet", mpcat40::kFloor},
    {"mat", mpcat40::kFloor}, {"floor mat", mpcat40::kFloor}, {"bath mat", mpcat40::kFloor},
    {"doormat", mpcat40::kFloor},
    {"ceiling", mpcat40::kCeiling}, {"roof", mpcat40::kCeiling},
    {"door", mpcat40::kDoor}, {"door frame", mpcat40::kDoor}, {"doorframe", mpcat40::kDoor},
    {"doorway", mpcat40::kDoor}, {"archway", mpcat40::kDoor}, {"door knob", mpcat40::kDoor},
    {"doorknob", mpcat40::kDoor}, {"garage door", mpcat40::kDoor},
    {"window", mpcat40::kWindow}, {"window frame", mpcat40::kWindow},
    {"windowsill", mpcat40::kWindow}, {"window sill", mpcat40::kWindow},
    {"windowpane", mpcat40::kWindow}, {"skylight", mpcat40::kWindow},
    {"stairs", mpcat40::kStairs}, {"stair", mpcat40::kStairs}, {"staircase", mpcat40::kStairs},
    {"stairway", mpcat40::kStairs}, {"step", mpcat40::kStairs}, {"steps", mpcat40::kStairs},
    {"column", mpcat40::kColumn}, {"pillar", mpcat40::kColumn}, {"post", mpcat40::kColumn},
    {"beam", mpcat40::kBeam},
    {"railing", mpcat40::kRailing}, {"rail", mpcat40::kRailing}, {"handrail", mpcat40::kRailing},
    {"banister", mpcat40::kRailing}, {"bannister", mpcat40::kRailing},
    // the goal categories
    {"chair", mpcat40::kChair}, {"armchair", mpcat40::kChair}, {"office chair", mpcat40::kChair},
    {"dining chair", mpcat40::kChair}, {"desk chair", mpcat40::kChair},
    {"rocking chair", mpcat40::kChair}, {"recliner", mpcat40::kChair},
    {"beanbag", mpcat40::kChair}, {"bean bag", mpcat40::kChair}, {"chairs", mpcat40::kChair},
    {"table", mpcat40::kTable}, {"desk", mpcat40::kTable}, {"dining table", mpcat40::kTable},
    {"coffee table", mpcat40::kTable}, {"side table", mpcat40::kTable},
    {"end table", mpcat40::kTable}, {"dressing table", mpcat40::kTable},
    {"picture", mpcat40::kPicture}, {"photo", mpcat40::kPicture},
    {"photograph", mpcat40::kPicture}, {"picture frame", mpcat40::kPicture},
    {"painting", mpcat40::kPicture}, {"poster", mpcat40::kPicture}, {"frame", mpcat40::kPicture},
    {"art", mpcat40::kPicture}, {"wall art", mpcat40::kPicture},
    {"cabinet", mpcat40::kCabinet}, {"cupboard", mpcat40::kCabinet},
    {"wardrobe", mpcat40::kCabinet}, {"cabinet door", mpcat40::kCabinet},
    {"cabinets", mpcat40::kCabinet},
    {"cushion", mpcat40::kCushion}, {"pillow", mpcat40::kCushion},
    {"throw pillow", mpcat40::kCushion}, {"pillows", mpcat40::kCushion},
    {"sofa", mpcat40::kSofa}, {"couch", mpcat40::kSofa}, {"sectional", mpcat40::kSofa},
    {"loveseat", mpcat40::kSofa}, {"sofa chair", mpcat40::kSofa},
    {"bed", mpcat40::kBed}, {"bed frame", mpcat40::kBed}, {"headboard", mpcat40::kBed},
    {"footboard", mpcat40::kBed}, {"mattress", mpcat40::kBed}, {"bedspread", mpcat40::kBed},
    {"bunk bed", mpcat40::kBed},
    {"chest of drawers", mpcat40::kChestOfDrawers}, {"dresser", mpcat40::kChestOfDrawers},
    {"drawer", mpcat40::kChestOfDrawers}, {"drawers", mpcat40::kChestOfDrawers},
    {"nightstand", mpcat40::kChestOfDrawers}, {"night stand", mpcat40::kChestOfDrawers},
    {"bedside table", mpcat40::kChestOfDrawers},
    {"plant", mpcat40::kPlant}, {"potted plant", mpcat40::kPlant},
    {"houseplant", mpcat40::kPlant}, {"flower", mpcat40::kPlant}, {"flowers", mpcat40::kPlant},
    {"plants", mpcat40::kPlant},
    {"sink", mpcat40::kSink}, {"washbasin", mpcat40::kSink}, {"basin", mpcat40::kSink},
    {"toilet", mpcat40::kToilet}, {"bidet", mpcat40::kToilet}, {"urinal", mpcat40::kToilet},
    {"stool", mpcat40::kStool}, {"bar stool", mpcat40::kStool}, {"footstool", mpcat40::kStool},
    {"ottoman", mpcat40::kStool},
    {"towel", mpcat40::kTowel}, {"towels", mpcat40::kTowel},
    {"tv", mpcat40::kTvMonitor}, {"television", mpcat40::kTvMonitor},
    {"tv monitor", mpcat40::kTvMonitor}, {"monitor", mpcat40::kTvMonitor},
    {"computer monitor", mpcat40::kTvMonitor}, {"tv screen", mpcat40::kTvMonitor},
    {"screen", mpcat40::kTvMonitor}, {"display", mpcat40::kTvMonitor},
    {"shower", mpcat40::kShower}, {"showerhead", mpcat40::kShower},
    {"shower head", mpcat40::kShower}, {"shower stall", mpcat40::kShower},
    {"shower cabin", mpcat40::kShower},
    {"bathtub", mpcat40::kBathtub}, {"bath tub", mpcat40::kBathtub}, {"tub", mpcat40::kBathtub},
    {"bath", mpcat40::kBathtub}, {"jacuzzi", mpcat40::kBathtub},
    {"counter", mpcat40::kCounter}, {"countertop", mpcat40::kCounter},
    {"kitchen island", mpcat40::kCounter}, {"island", mpcat40::kCounter},
    {"fireplace", mpcat40::kFireplace}, {"mantel", mpcat40::kFireplace},
    {"mantelpiece", mpcat40::kFireplace},
    {"gym equipment", mpcat40::kGymEquipment}, {"exercise equipment", mpcat40::kGymEquipment},
    {"exercise machine", mpcat40::kGymEquipment}, {"treadmill", mpcat40::kGymEquipment},
    {"exercise bike", mpcat40::kGymEquipment}, {"stationary bike", mpcat40::kGymEquipment},
    {"elliptical", mpcat40::kGymEquipment}, {"weight bench", mpcat40::kGymEquipment},
    {"dumbbell", mpcat40::kGymEquipment}, {"weights", mpcat40::kGymEquipment},
    {"seating", mpcat40::kSeating}, {"bench", mpcat40::kSeating}, {"seat", mpcat40::kSeating},
    {"window seat", mpcat40::kSeating},
    {"clothes", mpcat40::kClothes}, {"clothing", mpcat40::kClothes}, {"shirt", mpcat40::kClothes},
    {"jacket", mpcat40::kClothes}, {"coat", mpcat40::kClothes}, {"dress", mpcat40::kClothes},
    {"sweater", mpcat40::kClothes}, {"pants", mpcat40::kClothes},
    // other furnishings
    {"curtain", mpcat40::kCurtain}, {"curtains", mpcat40::kCurtain},
    {"drape", mpcat40::kCurtain}, {"drapes", mpcat40::kCurtain},
    {"curtain rod", mpcat40::kCurtain},
    {"mirror", mpcat40::kMirror},
    {"lamp", mpcat40::kLighting}, {"light", mpcat40::kLighting}, {"lampshade", mpcat40::kLighting},
    {"chandelier", mpcat40::kLighting}, {"spotlight", mpcat40::kLighting},
    {"light fixture", mpcat40::kLighting}, {"sconce", mpcat40::kLighting},
    {"shelf", mpcat40::kShelving}, {"shelves", mpcat40::kShelving},
    {"bookshelf", mpcat40::kShelving}, {"bookcase", mpcat40::kShelving},
    {"rack", mpcat40::kShelving},
    {"blinds", mpcat40::kBlinds}, {"blind", mpcat40::kBlinds}, {"window blind", mpcat40::kBlinds},
    {"window shade", mpcat40::kBlinds}, {"shade", mpcat40::kBlinds},
    {"board", mpcat40::kBoardPanel}, {"panel", mpcat40::kBoardPanel},
    {"whiteboard", mpcat40::kBoardPanel}, {"blackboard", mpcat40::kBoardPanel},
    {"chalkboard", mpcat40::kBoardPanel}, {"bulletin board", mpcat40::kBoardPanel},
    {"furniture", mpcat40::kFurniture}, {"stand", mpcat40::kFurniture},
    {"tv stand", mpcat40::kFurniture},
    {"appliance", mpcat40::kAppliances}, {"refrigerator", mpcat40::kAppliances},
    {"fridge", mpcat40::kAppliances}, {"stove", mpcat40::kAppliances},
    {"oven", mpcat40::kAppliances}, {"microwave", mpcat40::kAppliances},
    {"dishwasher", mpcat40::kAppliances}, {"washing machine", mpcat40::kAppliances},
    {"washer", mpcat40::kAppliances}, {"dryer", mpcat40::kAppliances},
    {"cooktop", mpcat40::kAppliances}, {"range hood", mpcat40::kAppliances},
    {"object", mpcat40::kObjects}, {"objects", mpcat40::kObjects}, {"box", mpcat40::kObjects},
    {"book", mpcat40::kObjects}, {"books", mpcat40::kObjects}, {"paper", mpcat40::kObjects},
    {"bag", mpcat40::kObjects}, {"vase", mpcat40::kObjects}, {"basket", mpcat40::kObjects},
    {"bottle", mpcat40::kObjects}, {"decoration", mpcat40::kObjects},
    {"decor", mpcat40::kObjects}, {"toy", mpcat40::kObjects},
    // no category
    {"void", mpcat40::kVoid}, {"remove", mpcat40::kVoid},
    {"unlabeled", mpcat40::kUnlabeled}, {"unknown", mpcat40::kUnlabeled},
    {"no label", mpcat40::kUnlabeled}};
// clang-format on

std::string normalise(std::string_view raw) {
  std::string out;
  for (char c : raw) {
    const char ch = (c == '_' || c == '-' || c == '\t')
                        ? ' '
                        : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ch == ' ' && (out.empty() || out.back() == ' ')) continue;
    out.push_back(ch);
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::optional<int> lookup(std::string_view name) {
  for (const RawCategory& rc : kRawCategories) {
    if (rc.name == name) return rc.mpcat40;
  }
  std::string underscored(name);
  std::replace(underscored.begin(), underscored.end(), ' ', '_');
  return mpcat40_from_name(underscored);
}

int mpcat40_of_raw(std::string_view raw) {
  const std::string name = normalise(raw);
  if (name.empty()) return mpcat40::kUnlabeled;
  if (const std::optional<int> m = lookup(name)) return *m;
  const size_t space = name.rfind(' ');
  if (space != std::string::npos) {
    if (const std::optional<int> m = lookup(std::string_view(name).substr(space + 1))) return *m;
  }
  return mpcat40::kMisc;
}

uint32_t pack(const Color3& c) {
  return (uint32_t{c.x()} << 16) | (uint32_t{c.y()} << 8) | uint32_t{c.z()};
}

// ---------------------------------------------------------------------------------------------
// the .semantic.txt file

struct Annotation {
  InstanceId id = 0;
  uint32_t color = 0;    // 0xRRGGBB
  std::string category;  // raw, without quotes
  int region = -1;       // -1: none
  std::string name;      // "<category>_<k>", k counting the lines of that category
};

// The comma-separated fields of a line; a field that starts with '"' runs to the next '"'.
// Nullopt for an unterminated quote or text between a closing quote and the next comma.
std::optional<std::vector<std::string_view>> split_csv(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (true) {
    while (i < line.size() && line[i] == ' ') ++i;
    if (i < line.size() && line[i] == '"') {
      const size_t close = line.find('"', i + 1);
      if (close == std::string_view::npos) return std::nullopt;
      fields.push_back(line.substr(i + 1, close - i - 1));
      i = close + 1;
      while (i < line.size() && line[i] == ' ') ++i;
      if (i < line.size() && line[i] != ',') return std::nullopt;
    } else {
      const size_t comma = std::min(line.find(',', i), line.size());
      std::string_view f = line.substr(i, comma - i);
      while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
      fields.push_back(f);
      i = comma;
    }
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  return fields;
}

std::vector<Annotation> read_annotations(const fs::path& path) {
  const std::string file = path.string();
  if (!detail::is_file(path)) throw Error(file + ": no such file");
  std::ifstream in(path);
  if (!in) throw Error(file + ": cannot be opened");

  // the header line
  std::string text;
  std::getline(in, text);
  if (!text.empty() && text.back() == '\r') text.pop_back();
  if (text != kHeader) {
    throw Error(file + ": line 1: expected the header '" + std::string(kHeader) + "', found '" +
                text.substr(0, 40) + "'");
  }

  // id,HEXRGB,"category",region per line
  std::vector<Annotation> out;
  std::unordered_map<InstanceId, int> line_of_id;
  std::unordered_map<uint32_t, int> line_of_color;
  int line_no = 1;
  while (std::getline(in, text)) {
    ++line_no;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string at = file + ": line " + std::to_string(line_no) + ": ";
    const std::optional<std::vector<std::string_view>> fields = split_csv(text);
    if (!fields) throw Error(at + "unbalanced quotes in '" + text.substr(0, 60) + "'");
    if (fields->size() != 4) {
      throw Error(at + std::to_string(fields->size()) +
                  " fields, expected 4 (id,HEXRGB,\"category\",region)");
    }
    const std::string_view f_id = (*fields)[0], f_color = (*fields)[1], f_region = (*fields)[3];

    Annotation a;
    int64_t id = 0;
    auto r = std::from_chars(f_id.data(), f_id.data() + f_id.size(), id);
    if (r.ec != std::errc() || r.ptr != f_id.data() + f_id.size()) {
      throw Error(at + "id '" + std::string(f_id) + "' is not an integer");
    }
    if (id < 0 || id >= static_cast<int64_t>(kUnlabeledId)) {
      throw Error(at + "id " + std::to_string(id) + " is outside 0.." +
                  std::to_string(kUnlabeledId - 1) + " (65535 marks unannotated faces)");
    }
    a.id = static_cast<InstanceId>(id);
    const bool hex = f_color.size() == 6 && std::all_of(f_color.begin(), f_color.end(), [](char c) {
                       return std::isxdigit(static_cast<unsigned char>(c)) != 0;
                     });
    if (!hex)
      throw Error(at + "colour '" + std::string(f_color) + "' is not 6 hex digits (RRGGBB)");
    std::from_chars(f_color.data(), f_color.data() + 6, a.color, 16);
    a.category = std::string((*fields)[2]);
    r = std::from_chars(f_region.data(), f_region.data() + f_region.size(), a.region);
    if (r.ec != std::errc() || r.ptr != f_region.data() + f_region.size()) {
      throw Error(at + "region '" + std::string(f_region) + "' is not an integer");
    }
    if (a.region < 0) a.region = -1;
    if (const auto [it, fresh] = line_of_id.emplace(a.id, line_no); !fresh) {
      throw Error(at + "id " + std::to_string(a.id) + " was already given on line " +
                  std::to_string(it->second));
    }
    if (const auto [it, fresh] = line_of_color.emplace(a.color, line_no); !fresh) {
      throw Error(at + "colour " + std::string(f_color) + " was already given on line " +
                  std::to_string(it->second));
    }
    out.push_back(std::move(a));
  }
  if (in.bad()) throw Error(file + ": read error");

  // habitat's instance names count the lines of each category in file order
  std::map<std::string, int> seen;
  for (Annotation& a : out) a.name = a.category + "_" + std::to_string(seen[a.category]++);
  return out;
}

// ---------------------------------------------------------------------------------------------
// the .semantic.glb file

struct SemanticGlb {
  detail::TriangleSoup soup;     // world frame; no colours; slots not yet assigned
  std::vector<uint32_t> colors;  // (ntri) each triangle's annotation colour, 0xRRGGBB
};

SemanticGlb read_semantic_glb(const fs::path& path) {
  const std::string file = path.string();
  if (!detail::is_file(path)) throw Error(file + ": no such file");

  // no vertex joining (nothing merges vertices of different colours), colours kept
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      file, aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    throw Error(file + ": assimp cannot read it: " + importer.GetErrorString());
  }

  // every mesh placement in the node tree, with its world transform
  std::vector<std::pair<unsigned, aiMatrix4x4>> placements;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack = {
      {scene->mRootNode, scene->mRootNode->mTransformation}};
  while (!stack.empty()) {
    const auto [node, world] = stack.back();
    stack.pop_back();
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      if (node->mMeshes[i] >= scene->mNumMeshes) {
        throw Error(file + ": node '" + std::string(node->mName.C_Str()) + "' names mesh " +
                    std::to_string(node->mMeshes[i]) + " but the file has " +
                    std::to_string(scene->mNumMeshes));
      }
      placements.emplace_back(node->mMeshes[i], world);
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) {
      stack.emplace_back(node->mChildren[c], world * node->mChildren[c]->mTransformation);
    }
  }
  bool has_normals = !placements.empty();
  for (const auto& [mi, world] : placements) {
    const aiMesh* m = scene->mMeshes[mi];
    if (!m->HasVertexColors(0)) {
      throw Error(file + ": mesh " + std::to_string(mi) + " ('" + std::string(m->mName.C_Str()) +
                  "') has no vertex colours (COLOR_0), which identify the objects");
    }
    has_normals = has_normals && m->HasNormals();
  }

  // the placed vertices; each triangle takes the colour two of its corners agree on, else
  // its first corner's
  SemanticGlb out;
  detail::TriangleSoup& soup = out.soup;
  for (const auto& [mi, world] : placements) {
    const aiMesh* m = scene->mMeshes[mi];
    const auto base = static_cast<uint32_t>(soup.positions.size());
    const aiMatrix3x3 normal_matrix = aiMatrix3x3(world).Inverse().Transpose();
    std::vector<uint32_t> vertex_color(m->mNumVertices);
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      const aiVector3D p = world * m->mVertices[v];
      soup.positions.emplace_back(p.x, p.y, p.z);
      if (!soup.positions.back().allFinite()) {
        throw Error(file + ": mesh " + std::to_string(mi) + " vertex " + std::to_string(v) +
                    " is not finite");
      }
      if (has_normals) {
        const aiVector3D n = (normal_matrix * m->mNormals[v]).NormalizeSafe();
        soup.normals.emplace_back(n.x, n.y, n.z);
      }
      const aiColor4D& c = m->mColors[0][v];
      vertex_color[v] = pack(Color3(detail::to_channel(c.r, true), detail::to_channel(c.g, true),
                                    detail::to_channel(c.b, true)));
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines were removed, polygons split
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= m->mNumVertices) {
          throw Error(file + ": mesh " + std::to_string(mi) + " face " + std::to_string(f) +
                      " has vertex index " + std::to_string(face.mIndices[k]) +
                      " but the mesh has " + std::to_string(m->mNumVertices) + " vertices");
        }
        soup.indices.push_back(base + face.mIndices[k]);
      }
      const uint32_t c0 = vertex_color[face.mIndices[0]], c1 = vertex_color[face.mIndices[1]],
                     c2 = vertex_color[face.mIndices[2]];
      out.colors.push_back(c1 == c2 ? c1 : c0);
    }
  }
  return out;
}

// "a/b/X.basis.glb" -> "X"; "" when the name has none of the HM3D suffixes.
std::string scene_id_of(const fs::path& path) {
  const std::string name = path.filename().string();
  for (std::string_view suffix : {".basis.glb", ".semantic.glb", ".glb"}) {
    if (name.size() > suffix.size() && name.ends_with(suffix)) {
      return name.substr(0, name.size() - suffix.size());
    }
  }
  return "";
}

}  // namespace

bool is_hm3d_scene(const fs::path& path) {
  const std::string id = scene_id_of(path);
  if (id.empty()) return false;
  return detail::is_file(path.parent_path() / (id + ".semantic.glb")) &&
         detail::is_file(path.parent_path() / (id + ".semantic.txt"));
}

SceneData load_hm3d(const fs::path& path) {
  // the path the episode names must be there; the semantic files beside it are read
  const std::string id = scene_id_of(path);
  if (id.empty()) {
    throw Error(
        path.string() +
        ": not an HM3D scene path (expected <id>.basis.glb, <id>.glb or <id>.semantic.glb)");
  }
  if (!detail::is_file(path)) throw Error(path.string() + ": no such file");
  const fs::path dir = path.parent_path();
  const std::vector<Annotation> annotations = read_annotations(dir / (id + ".semantic.txt"));
  SemanticGlb glb = read_semantic_glb(dir / (id + ".semantic.glb"));

  // the annotations that own faces, in id order, then one instance for all other faces
  std::unordered_map<uint32_t, size_t> annotation_of_color;
  for (size_t i = 0; i < annotations.size(); ++i) annotation_of_color[annotations[i].color] = i;
  std::vector<char> present(annotations.size(), 0);
  bool any_unlabeled = false;
  std::vector<int64_t> annotation_of_triangle(glb.colors.size(), -1);
  for (size_t t = 0; t < glb.colors.size(); ++t) {
    const auto it = annotation_of_color.find(glb.colors[t]);
    if (it == annotation_of_color.end()) {
      any_unlabeled = true;
    } else {
      present[it->second] = 1;
      annotation_of_triangle[t] = static_cast<int64_t>(it->second);
    }
  }
  std::vector<size_t> order;  // annotation indices of the instances, by id
  for (size_t i = 0; i < annotations.size(); ++i) {
    if (present[i]) order.push_back(i);
  }
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return annotations[a].id < annotations[b].id; });
  std::vector<uint32_t> slot_of_annotation(annotations.size(), 0);
  for (size_t s = 0; s < order.size(); ++s) slot_of_annotation[order[s]] = static_cast<uint32_t>(s);
  const auto unlabeled_slot = static_cast<uint32_t>(order.size());
  const size_t nslots = order.size() + (any_unlabeled ? 1 : 0);
  glb.soup.slots.resize(glb.colors.size());
  for (size_t t = 0; t < glb.colors.size(); ++t) {
    const int64_t a = annotation_of_triangle[t];
    glb.soup.slots[t] = a < 0 ? unlabeled_slot : slot_of_annotation[static_cast<size_t>(a)];
  }

  SceneData data;
  data.name = id;
  data.closed_geometry = false;
  data.meshes = detail::split_by_slot(glb.soup, nslots);
  // the render mesh: the plain release's <id>.glb (JPEG textures), y-up as onav; Basis
  // textures cannot be decoded here, so a scene with only its .basis.glb is drawn from the
  // semantic mesh: grey, with the lighting generated houses bake (drawn unlit, flat grey
  // would show no shape at all)
  const fs::path plain = dir / (id + ".glb");
  if (detail::is_file(plain)) {
    RenderMesh render = read_render_mesh(plain, Eigen::Matrix3f::Identity());
    data.render_meshes = std::move(render.meshes);
    data.textures = std::move(render.textures);
  } else {
    bake_shading(&data);
    data.notes.push_back(path.string() +
                         ": Basis-compressed textures cannot be decoded with Debian's libraries, so "
                         "this scene renders untextured (grey, its lighting baked, from its semantic "
                         "mesh); the plain <id>.glb release renders textured");
  }

  // one level spanning the scene (HM3D annotates no storeys); a room per region id
  Eigen::AlignedBox3f all;
  for (const Mesh& m : data.meshes) all.extend(detail::bounds_of(m));
  if (!all.isEmpty()) data.levels.push_back({all.min().y(), all.max().y(), all});
  std::map<int, int> room_of_region;
  for (size_t s = 0; s < order.size(); ++s) {
    const int region = annotations[order[s]].region;
    if (region >= 0) room_of_region.emplace(region, 0);
  }
  for (auto& [region, room] : room_of_region) {
    room = static_cast<int>(data.rooms.size());
    data.rooms.push_back({"", 0, Eigen::AlignedBox3f()});
  }

  // the instance table
  data.instances.resize(nslots);
  for (size_t s = 0; s < nslots; ++s) {
    Instance& inst = data.instances[s];
    inst.bounds = detail::bounds_of(data.meshes[s]);
    inst.level = data.levels.empty() ? -1 : 0;
    if (s == unlabeled_slot) {
      inst.id = kUnlabeledId;
      inst.mpcat40 = mpcat40::kUnlabeled;
      inst.name = "unlabeled";
    } else {
      const Annotation& a = annotations[order[s]];
      inst.id = a.id;
      inst.mpcat40 = mpcat40_of_raw(a.category);
      inst.name = a.name;
      inst.raw_category = a.category;
      if (a.region >= 0) {
        inst.room = room_of_region.at(a.region);
        data.rooms[static_cast<size_t>(inst.room)].bounds.extend(inst.bounds);
      }
    }
    inst.goal_category = goal_category_of_mpcat40(inst.mpcat40);
  }
  return data;
}

}  // namespace onav::sim
