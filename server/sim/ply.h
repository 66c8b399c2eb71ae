// Private to onav_sim_io: a reader for binary little-endian PLY files (MP3D's _semantic.ply)
// and the triangle soup both real-scene loaders (mp3d.cpp, hm3d.cpp) split into per-instance
// meshes.
//
// The reader parses any header generically: every element and property is read in the
// declared order and with the declared types, so properties it was not asked for (normals,
// texture coordinates, extra per-face ids) are skipped rather than misread. It never reads
// past the end of the file: a body shorter than the header promises is an onav::Error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "server/sim/scene.h"

namespace onav::sim::ply {

// The scalar types of PLY ("char" = kInt8, "uchar" = kUint8, ..., "double" = kFloat64).
enum class Type : uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct Property {
  std::string name;
  Type type = Type::kFloat32;  // the value's type, or each list item's
  bool is_list = false;
  Type count_type = Type::kUint8;  // lists only: the type of the item count
};

struct Element {
  std::string name;
  uint64_t count = 0;                // records in the body
  std::vector<Property> properties;  // in the order of the header (and of each record)

  // The index of the property called `name`, or -1.
  int find(std::string_view name) const;
};

// One property to extract in Reader::read: its values converted to float (`floats`) or to
// int64 (`ints`; refused for float-typed properties), exactly one of the two set. A list
// property appends all items of all records and, in `list_sizes`, each record's item count.
struct Request {
  std::string_view element;
  std::string_view property;
  std::vector<float>* floats = nullptr;
  std::vector<int64_t>* ints = nullptr;
  std::vector<uint32_t>* list_sizes = nullptr;  // required for list properties
};

class Reader {
 public:
  // Reads the file at `path` and parses its header. Throws onav::Error naming the file (and
  // the header line) when the file is missing, is not PLY, is not binary_little_endian 1.0,
  // declares an unknown type or a malformed line, has no end_header, or is shorter than the
  // fixed-size parts of its elements need.
  explicit Reader(std::filesystem::path path);

  const std::filesystem::path& path() const { return path_; }
  const std::vector<Element>& elements() const { return elements_; }
  // The element called `name`, or nullptr.
  const Element* element(std::string_view name) const;

  // Fills every request's vectors in one pass over the body. Throws onav::Error naming the
  // file for a requested element or property that does not exist, a float property asked for
  // as integers, a list without list_sizes, and a body that ends inside a record (naming the
  // element and the record).
  void read(std::span<const Request> requests) const;

 private:
  std::filesystem::path path_;
  std::string bytes_;       // the whole file
  size_t body_offset_ = 0;  // first byte after end_header
  std::vector<Element> elements_;
};

}  // namespace onav::sim::ply

namespace onav::sim::detail {

// An indexed triangle mesh in the world frame with one slot (an instance's position in the
// instance table) per triangle.
struct TriangleSoup {
  std::vector<Eigen::Vector3f> positions;  // (nvert) world frame, metres
  std::vector<Eigen::Vector3f> normals;    // (nvert) or empty
  std::vector<Color3> colors;              // (nvert) or empty
  std::vector<uint32_t> indices;           // (3 * ntri), each < nvert
  std::vector<uint32_t> slots;             // (ntri) the instance each triangle belongs to
};

// One mesh per slot 0..nslots-1: slot k's triangles, with copies of just the vertices they
// use (a vertex shared by two slots is duplicated). Triangle order within a slot is kept.
// ONAV_CHECKs that indices and slots are in range.
std::vector<Mesh> split_by_slot(const TriangleSoup& soup, size_t nslots);

// The axis-aligned box of a mesh's positions (empty for an empty mesh).
Eigen::AlignedBox3f bounds_of(const Mesh& mesh);

// A colour channel: `v` in 0..1 (unit_range) or 0..255, rounded and clamped to 0..255.
uint8_t to_channel(float v, bool unit_range);

// Whether `path` is a regular file (false rather than an exception on any error).
bool is_file(const std::filesystem::path& path);

}  // namespace onav::sim::detail
