#include "server/sim/ply.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <numeric>
#include <sstream>

#include "common/check.h"

namespace onav::sim::ply {

namespace {

static_assert(std::endian::native == std::endian::little,
              "the PLY reader copies little-endian values as they are");

struct TypeName {
  std::string_view name;
  Type type;
};

// both spellings PLY allows
constexpr TypeName kTypeNames[] = {
    {"char", Type::kInt8},      {"int8", Type::kInt8},       {"uchar", Type::kUint8},
    {"uint8", Type::kUint8},    {"short", Type::kInt16},     {"int16", Type::kInt16},
    {"ushort", Type::kUint16},  {"uint16", Type::kUint16},   {"int", Type::kInt32},
    {"int32", Type::kInt32},    {"uint", Type::kUint32},     {"uint32", Type::kUint32},
    {"float", Type::kFloat32},  {"float32", Type::kFloat32}, {"double", Type::kFloat64},
    {"float64", Type::kFloat64}};

size_t size_of(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 0;
}

bool is_float(Type t) { return t == Type::kFloat32 || t == Type::kFloat64; }

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) words.push_back(line.substr(begin, i - begin));
  }
  return words;
}

// A value of type `t` at `p` (which holds at least size_of(t) bytes), widened.
template <typename T>
T load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

double value_as_double(Type t, const char* p) {
  switch (t) {
    case Type::kInt8:
      return load<int8_t>(p);
    case Type::kUint8:
      return load<uint8_t>(p);
    case Type::kInt16:
      return load<int16_t>(p);
    case Type::kUint16:
      return load<uint16_t>(p);
    case Type::kInt32:
      return load<int32_t>(p);
    case Type::kUint32:
      return load<uint32_t>(p);
    case Type::kFloat32:
      return load<float>(p);
    case Type::kFloat64:
      return load<double>(p);
  }
  return 0;
}

int64_t value_as_int(Type t, const char* p) {
  switch (t) {
    case Type::kInt8:
      return load<int8_t>(p);
    case Type::kUint8:
      return load<uint8_t>(p);
    case Type::kInt16:
      return load<int16_t>(p);
    case Type::kUint16:
      return load<uint16_t>(p);
    case Type::kInt32:
      return load<int32_t>(p);
    case Type::kUint32:
      return load<uint32_t>(p);
    case Type::kFloat32:
    case Type::kFloat64:
      break;  // refused before reading
  }
  ONAV_CHECK_MSG(false, "float PLY property read as an integer");
  return 0;
}

// Where one property's values go.
struct Target {
  std::vector<float>* floats = nullptr;
  std::vector<int64_t>* ints = nullptr;
  std::vector<uint32_t>* list_sizes = nullptr;
};

void store(const Target& target, Type t, const char* p) {
  if (target.floats) target.floats->push_back(static_cast<float>(value_as_double(t, p)));
  if (target.ints) target.ints->push_back(value_as_int(t, p));
}

}  // namespace

int Element::find(std::string_view prop) const {
  for (size_t i = 0; i < properties.size(); ++i) {
    if (properties[i].name == prop) return static_cast<int>(i);
  }
  return -1;
}

Reader::Reader(std::filesystem::path path) : path_(std::move(path)) {
  const std::string file = path_.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path_, ec)) throw Error(file + ": no such file");
  std::ifstream in(path_, std::ios::binary);
  if (!in) throw Error(file + ": cannot be opened");
  bytes_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(file + ": read error");

  // the header: ASCII lines up to end_header
  size_t pos = 0;
  int line_no = 0;
  bool ended = false;
  while (!ended) {
    if (pos >= bytes_.size()) {
      throw Error(file + ": bad PLY header: no end_header line");
    }
    const size_t nl = bytes_.find('\n', pos);
    const size_t end = nl == std::string::npos ? bytes_.size() : nl;
    std::string_view line(bytes_.data() + pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl == std::string::npos ? bytes_.size() : nl + 1;
    ++line_no;
    const std::string at = file + ": bad PLY header: line " + std::to_string(line_no) + ": ";
    const std::vector<std::string_view> w = split_words(line);

    // the magic, then the format
    if (line_no == 1) {
      if (line != "ply") throw Error(file + ": bad PLY header: the file does not start with 'ply'");
      continue;
    }
    if (w.empty()) throw Error(at + "empty line");
    if (line_no == 2) {
      if (w[0] != "format" || w.size() != 3) throw Error(at + "expected 'format <type> 1.0'");
      if (w[1] != "binary_little_endian" || w[2] != "1.0") {
        throw Error(at + "format '" + std::string(w[1]) + " " + std::string(w[2]) +
                    "' is not supported (only binary_little_endian 1.0)");
      }
      continue;
    }

    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      ended = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) throw Error(at + "expected 'element <name> <count>'");
      Element e;
      e.name = std::string(w[1]);
      const auto [ptr, err] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (err != std::errc() || ptr != w[2].data() + w[2].size()) {
        throw Error(at + "element count '" + std::string(w[2]) + "' is not a count");
      }
      if (element(e.name)) throw Error(at + "element '" + e.name + "' declared twice");
      elements_.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (elements_.empty()) throw Error(at + "property before any element");
      auto type_of = [&](std::string_view name) {
        for (const TypeName& tn : kTypeNames) {
          if (tn.name == name) return tn.type;
        }
        throw Error(at + "unknown type '" + std::string(name) + "'");
      };
      Property p;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5) throw Error(at + "expected 'property list <count type> <type> <name>'");
        p.is_list = true;
        p.count_type = type_of(w[2]);
        if (is_float(p.count_type)) throw Error(at + "a list count cannot be a float");
        p.type = type_of(w[3]);
        p.name = std::string(w[4]);
      } else {
        if (w.size() != 3) throw Error(at + "expected 'property <type> <name>'");
        p.type = type_of(w[1]);
        p.name = std::string(w[2]);
      }
      if (elements_.back().find(p.name) >= 0) {
        throw Error(at + "property '" + p.name + "' declared twice");
      }
      elements_.back().properties.push_back(std::move(p));
    } else {
      throw Error(at + "unknown keyword '" + std::string(w[0]) + "'");
    }
  }
  body_offset_ = pos;

  // the fixed-size part of every record must fit in the body
  const uint64_t body = bytes_.size() - body_offset_;
  uint64_t need = 0;
  for (const Element& e : elements_) {
    uint64_t record = 0;
    for (const Property& p : e.properties) record += size_of(p.is_list ? p.count_type : p.type);
    if (record == 0) continue;
    if (e.count > (body - std::min(need, body)) / record) {
      throw Error(file + ": truncated: the header promises " + std::to_string(e.count) + " " +
                  e.name + " records of at least " + std::to_string(record) +
                  " bytes each, but the body has only " + std::to_string(body) + " bytes");
    }
    need += e.count * record;
  }
}

const Element* Reader::element(std::string_view name) const {
  for (const Element& e : elements_) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

void Reader::read(std::span<const Request> requests) const {
  const std::string file = path_.string();

  // each request's element and property
  std::vector<std::vector<Target>> targets(elements_.size());
  for (size_t e = 0; e < elements_.size(); ++e) targets[e].resize(elements_[e].properties.size());
  for (const Request& r : requests) {
    ONAV_CHECK((r.floats == nullptr) != (r.ints == nullptr));
    const Element* e = element(r.element);
    if (!e) throw Error(file + ": no element '" + std::string(r.element) + "'");
    const int p = e->find(r.property);
    if (p < 0) {
      throw Error(file + ": element '" + e->name + "' has no property '" + std::string(r.property) +
                  "'");
    }
    const Property& prop = e->properties[static_cast<size_t>(p)];
    if (r.ints && is_float(prop.type)) {
      throw Error(file + ": property '" + e->name + "." + prop.name +
                  "' is a float, expected an integer type");
    }
    ONAV_CHECK_MSG(!prop.is_list || r.list_sizes, "a list PLY property needs list_sizes");
    Target& t = targets[static_cast<size_t>(e - elements_.data())][static_cast<size_t>(p)];
    t = Target{r.floats, r.ints, prop.is_list ? r.list_sizes : nullptr};
    if (!prop.is_list) {
      if (t.floats) t.floats->reserve(t.floats->size() + e->count);
      if (t.ints) t.ints->reserve(t.ints->size() + e->count);
    } else {
      t.list_sizes->reserve(t.list_sizes->size() + e->count);
    }
  }

  // one pass over the body, element by element, record by record
  const char* const data = bytes_.data();
  const size_t size = bytes_.size();
  size_t at = body_offset_;
  for (size_t ei = 0; ei < elements_.size(); ++ei) {
    const Element& e = elements_[ei];
    const std::vector<Target>& tg = targets[ei];
    auto truncated = [&](uint64_t record) {
      return Error(file + ": truncated: " + e.name + " record " + std::to_string(record) + " of " +
                   std::to_string(e.count) + " ends past the end of the file (" +
                   std::to_string(size) + " bytes)");
    };
    const bool has_list = std::any_of(e.properties.begin(), e.properties.end(),
                                      [](const Property& p) { return p.is_list; });
    const bool wanted = std::any_of(
        tg.begin(), tg.end(), [](const Target& t) { return t.floats || t.ints || t.list_sizes; });

    // fixed-size records nobody asked for: skip them whole (the header check sized them)
    if (!has_list && !wanted) {
      size_t record = 0;
      for (const Property& p : e.properties) record += size_of(p.type);
      if (record > 0 && e.count > (size - at) / record) throw truncated((size - at) / record);
      at += e.count * record;
      continue;
    }

    for (uint64_t r = 0; r < e.count; ++r) {
      for (size_t pi = 0; pi < e.properties.size(); ++pi) {
        const Property& p = e.properties[pi];
        const Target& t = tg[pi];
        if (!p.is_list) {
          const size_t n = size_of(p.type);
          if (size - at < n) throw truncated(r);
          store(t, p.type, data + at);
          at += n;
          continue;
        }
        // a list: its count, then that many items
        const size_t cn = size_of(p.count_type);
        if (size - at < cn) throw truncated(r);
        const int64_t count = value_as_int(p.count_type, data + at);
        at += cn;
        if (count < 0) {
          throw Error(file + ": " + e.name + " record " + std::to_string(r) + ": list '" + p.name +
                      "' has a negative length " + std::to_string(count));
        }
        const size_t n = size_of(p.type);
        if (static_cast<uint64_t>(count) > (size - at) / n) throw truncated(r);
        if (t.list_sizes) {
          if (count > std::numeric_limits<uint32_t>::max()) throw truncated(r);
          t.list_sizes->push_back(static_cast<uint32_t>(count));
          for (int64_t k = 0; k < count; ++k)
            store(t, p.type, data + at + static_cast<size_t>(k) * n);
        }
        at += static_cast<size_t>(count) * n;
      }
    }
  }
}

}  // namespace onav::sim::ply

namespace onav::sim::detail {

std::vector<Mesh> split_by_slot(const TriangleSoup& soup, size_t nslots) {
  const size_t ntri = soup.slots.size();
  const size_t nvert = soup.positions.size();
  ONAV_CHECK(soup.indices.size() == 3 * ntri);
  ONAV_CHECK(soup.normals.empty() || soup.normals.size() == nvert);
  ONAV_CHECK(soup.colors.empty() || soup.colors.size() == nvert);

  // triangles grouped by slot; a counting sort keeps their order within a slot
  std::vector<size_t> start(nslots + 1, 0);
  for (uint32_t s : soup.slots) {
    ONAV_CHECK(s < nslots);
    ++start[s + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<uint32_t> order(ntri);
  std::vector<size_t> next(start.begin(), start.end() - 1);
  for (size_t t = 0; t < ntri; ++t) order[next[soup.slots[t]]++] = static_cast<uint32_t>(t);

  // each slot's mesh numbers the vertices it uses in first-use order
  std::vector<Mesh> meshes(nslots);
  std::vector<uint32_t> local(nvert, 0);
  std::vector<size_t> owner(nvert, std::numeric_limits<size_t>::max());
  for (size_t s = 0; s < nslots; ++s) {
    Mesh& m = meshes[s];
    m.indices.reserve(3 * (start[s + 1] - start[s]));
    for (size_t k = start[s]; k < start[s + 1]; ++k) {
      const size_t t = order[k];
      for (size_t c = 0; c < 3; ++c) {
        const uint32_t v = soup.indices[3 * t + c];
        ONAV_CHECK(v < nvert);
        if (owner[v] != s) {
          owner[v] = s;
          local[v] = static_cast<uint32_t>(m.positions.size());
          m.positions.push_back(soup.positions[v]);
          if (!soup.normals.empty()) m.normals.push_back(soup.normals[v]);
          if (!soup.colors.empty()) m.colors.push_back(soup.colors[v]);
        }
        m.indices.push_back(local[v]);
      }
    }
  }
  return meshes;
}

Eigen::AlignedBox3f bounds_of(const Mesh& mesh) {
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : mesh.positions) box.extend(p);
  return box;
}

uint8_t to_channel(float v, bool unit_range) {
  const float scaled = unit_range ? v * 255.0f : v;
  if (!(scaled > 0.0f)) return 0;  // also NaN
  if (scaled >= 255.0f) return 255;
  return static_cast<uint8_t>(std::lround(scaled));
}

bool is_file(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

}  // namespace onav::sim::detail
