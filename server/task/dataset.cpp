#include "server/task/dataset.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <set>
#include <string_view>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>
#include <openssl/evp.h>
#include <unistd.h>
#include <zlib.h>

#include "common/check.h"
#include "common/file.h"

namespace onav::task {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kTaskMapKey = "category_to_task_category_id";
constexpr const char* kMp3dMapKey = "category_to_mp3d_category_id";
constexpr const char* kAnnotationMapKey = "category_to_scene_annotation_category_id";
// zlib takes sizes as uInt: feed it at most this much at a time
constexpr size_t kZlibChunk = size_t{1} << 30;

std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }

// ---------------------------------------------------------------------------------------------
// files and gzip

std::string read_file_bytes(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(name + ": is a directory, not a dataset file");
  std::FILE* f = std::fopen(name.c_str(), "rb");
  if (!f) throw Error(name + ": cannot open: " + std::strerror(errno));
  // read in blocks until end of file
  std::string bytes;
  char buf[1 << 16];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(name + ": cannot read: " + std::strerror(errno));
  return bytes;
}

// Inflates every gzip member of `bytes` (windowBits 15 + 16: gzip only, no zlib or raw).
std::string gunzip(const std::string& bytes, const std::string& name) {
  // the magic number first, for a clearer message than zlib's
  if (bytes.size() < 2 || static_cast<unsigned char>(bytes[0]) != 0x1f ||
      static_cast<unsigned char>(bytes[1]) != 0x8b) {
    throw Error(name + ": not a gzip file (" +
                (bytes.empty() ? std::string("the file is empty")
                               : "it does not start with the gzip magic bytes 1f 8b") +
                ")");
  }
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 16) != Z_OK) throw Error(name + ": cannot start zlib's inflate");
  std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&zs, inflateEnd);

  std::string out;
  const auto* next = reinterpret_cast<const Bytef*>(bytes.data());
  size_t left = bytes.size();
  char buf[1 << 16];
  while (true) {
    // refill the input when zlib has taken all it was given
    if (zs.avail_in == 0 && left > 0) {
      const size_t take = std::min(left, kZlibChunk);
      zs.next_in = const_cast<Bytef*>(next);
      zs.avail_in = static_cast<uInt>(take);
      next += take;
      left -= take;
    }
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof buf;
    const int rc = inflate(&zs, Z_NO_FLUSH);
    out.append(buf, sizeof buf - zs.avail_out);
    if (rc == Z_OK) continue;
    // the end of a member: done, or another member follows (as `cat a.gz b.gz` makes)
    if (rc == Z_STREAM_END) {
      const size_t rest = zs.avail_in + left;
      if (rest == 0) break;
      const Bytef* at = zs.avail_in > 0 ? zs.next_in : next;
      if (rest < 2 || at[0] != 0x1f || at[1] != 0x8b) {
        throw Error(name + ": " + std::to_string(rest) +
                    " bytes of trailing data after the gzip stream");
      }
      inflateReset(&zs);
      continue;
    }
    // no progress with all the input taken: the file ends inside the stream
    if (rc == Z_BUF_ERROR && zs.avail_in == 0 && left == 0) {
      throw Error(name + ": truncated gzip file (its " + std::to_string(bytes.size()) +
                  " bytes end before the end of the compressed stream)");
    }
    if (rc == Z_MEM_ERROR) throw Error(name + ": out of memory while inflating");
    throw Error(name + ": corrupt gzip data (" +
                (zs.msg ? std::string(zs.msg) : "zlib error " + std::to_string(rc)) + ")");
  }
  return out;
}

// Deflates `text` into one gzip member with a fixed header (mtime 0, no name, OS unix), so the
// same text always gives the same bytes with a given zlib.
std::string gzip(const std::string& text, const std::string& name) {
  z_stream zs{};
  if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) !=
      Z_OK) {
    throw Error(name + ": cannot start zlib's deflate");
  }
  std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&zs, deflateEnd);
  gz_header header{};
  header.time = 0;
  header.os = 3;
  if (deflateSetHeader(&zs, &header) != Z_OK) throw Error(name + ": cannot set the gzip header");

  std::string out;
  const auto* next = reinterpret_cast<const Bytef*>(text.data());
  size_t left = text.size();
  char buf[1 << 16];
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    // hand zlib the next chunk of input, and finish once it has the last one
    if (zs.avail_in == 0 && left > 0) {
      const size_t take = std::min(left, kZlibChunk);
      zs.next_in = const_cast<Bytef*>(next);
      zs.avail_in = static_cast<uInt>(take);
      next += take;
      left -= take;
    }
    const int flush = left == 0 ? Z_FINISH : Z_NO_FLUSH;
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof buf;
    rc = deflate(&zs, flush);
    if (rc == Z_STREAM_ERROR) throw Error(name + ": zlib's deflate failed");
    out.append(buf, sizeof buf - zs.avail_out);
  }
  return out;
}

// Refuses JSON nested deeper than habitat's files ever are, before nlohmann's recursive copy
// and dump could run out of stack on it.
void check_nesting(const std::string& text, const std::string& name) {
  constexpr int kMaxDepth = 256;
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) {
        throw Error(name + ": JSON nested deeper than " + std::to_string(kMaxDepth) +
                    " levels (at byte " + std::to_string(i) + ")");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

json load_json(const fs::path& path) {
  const std::string name = path.string();
  const std::string text = gunzip(read_file_bytes(path), name);
  check_nesting(text, name);
  try {
    json j = json::parse(text);
    if (!j.is_object()) {
      throw Error(name + ": the JSON document is " + std::string(j.type_name()) +
                  ", expected an object");
    }
    return j;
  } catch (const json::exception& e) {
    // nlohmann's message without its "[json.exception.parse_error.101] " prefix
    std::string what = e.what();
    if (const size_t at = what.find("] "); what.starts_with("[json.") && at != std::string::npos) {
      what.erase(0, at + 2);
    }
    throw Error(name + ": invalid JSON: " + what);
  }
}

// ---------------------------------------------------------------------------------------------
// parsing: `ctx` is "<file>: episode 3 (episode_id "1486")" and the like

std::string describe(const json& v) {
  if (v.is_array()) {
    const bool numbers =
        std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); });
    return "an array of " + std::to_string(v.size()) + (numbers ? " numbers" : " values");
  }
  if (v.is_number_float()) return "the number " + v.dump();
  if (v.is_number()) return "the integer " + v.dump();
  if (v.is_null()) return "null";
  return std::string("a ") + v.type_name();
}

[[noreturn]] void fail(const std::string& ctx, const std::string& field, const std::string& what) {
  throw Error(ctx + ": " + field + " " + what);
}

const json& member(const json& obj, const char* key, const std::string& ctx) {
  auto it = obj.find(key);
  if (it == obj.end()) fail(ctx, key, "is missing");
  return *it;
}

std::string get_string(const json& obj, const char* key, const std::string& ctx) {
  const json& v = member(obj, key, ctx);
  if (!v.is_string()) fail(ctx, key, "must be a string, got " + describe(v));
  return v.get<std::string>();
}

// A number as float; one beyond float's range is refused, as it could not be written back.
bool to_float(const json& v, float* out) {
  if (!v.is_number()) return false;
  *out = static_cast<float>(v.get<double>());
  return std::isfinite(*out);
}

float get_float(const json& obj, const char* key, const std::string& ctx) {
  const json& v = member(obj, key, ctx);
  if (!v.is_number()) fail(ctx, key, "must be a number, got " + describe(v));
  float f = 0;
  if (!to_float(v, &f)) fail(ctx, key, "is " + v.dump() + ", beyond float's range");
  return f;
}

int64_t get_int(const json& v, const std::string& ctx, const std::string& field, int64_t lo,
                int64_t hi) {
  if (!v.is_number_integer()) fail(ctx, field, "must be an integer, got " + describe(v));
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(hi)) {
    fail(ctx, field, "is out of range: " + v.dump());
  }
  const int64_t x = v.get<int64_t>();
  if (x < lo || x > hi) fail(ctx, field, "is out of range: " + v.dump());
  return x;
}

template <int N>
Eigen::Matrix<float, N, 1> get_floats(const json& obj, const char* key, const std::string& ctx) {
  const json& v = member(obj, key, ctx);
  const bool numbers = v.is_array() && v.size() == N &&
                       std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); });
  if (!numbers) fail(ctx, key, "must be " + std::to_string(N) + " numbers, got " + describe(v));
  Eigen::Matrix<float, N, 1> out;
  for (int i = 0; i < N; ++i) {
    const json& x = v[static_cast<size_t>(i)];
    if (!to_float(x, &out[i])) fail(ctx, key, "has " + x.dump() + ", beyond float's range");
  }
  return out;
}

// file order [x, y, z, w]
Eigen::Quaternionf get_rotation(const json& obj, const char* key, const std::string& ctx) {
  const Eigen::Vector4f q = get_floats<4>(obj, key, ctx);
  return Eigen::Quaternionf(q[3], q[0], q[1], q[2]);
}

// The fields of `obj` other than `known`, as a compact JSON object.
std::string rest_of(const json& obj, std::initializer_list<const char*> known) {
  json rest = json::object();
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const bool is_known =
        std::any_of(known.begin(), known.end(), [&](const char* k) { return it.key() == k; });
    if (!is_known) rest[it.key()] = it.value();
  }
  return rest.dump();
}

std::map<std::string, int> parse_category_map(const json& v, const std::string& ctx,
                                              const std::string& key) {
  if (!v.is_object()) {
    fail(ctx, key, "must be an object of category -> integer, got " + describe(v));
  }
  std::map<std::string, int> out;
  for (auto it = v.begin(); it != v.end(); ++it) {
    out[it.key()] =
        static_cast<int>(get_int(it.value(), ctx, key + "[" + in_quotes(it.key()) + "]",
                                 std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
  }
  return out;
}

Episode parse_episode(const json& e, const std::string& file, size_t index) {
  std::string ctx = file + ": episode " + std::to_string(index);
  if (!e.is_object()) throw Error(ctx + ": must be an object, got " + describe(e));
  // the id first, so that every later message can name it
  Episode ep;
  ep.episode_id = get_string(e, "episode_id", ctx);
  ctx += " (episode_id " + in_quotes(ep.episode_id) + ")";
  ep.scene_id = get_string(e, "scene_id", ctx);
  ep.start_position = get_floats<3>(e, "start_position", ctx);
  ep.start_rotation = get_rotation(e, "start_rotation", ctx);
  ep.object_category = get_string(e, "object_category", ctx);

  // `info`: the two distances are required, the closest goal is optional (null stays verbatim)
  const json& info = member(e, "info", ctx);
  if (!info.is_object()) fail(ctx, "info", "must be an object, got " + describe(info));
  const std::string info_ctx = ctx + ": info";
  ep.geodesic_distance = get_float(info, "geodesic_distance", info_ctx);
  ep.euclidean_distance = get_float(info, "euclidean_distance", info_ctx);
  auto closest = info.find("closest_goal_object_id");
  const bool has_closest = closest != info.end() && !closest->is_null();
  if (has_closest) {
    ep.closest_goal_object_id = get_int(*closest, info_ctx, "closest_goal_object_id", 0,
                                        std::numeric_limits<int64_t>::max());
  }
  ep.info_extra_json =
      has_closest
          ? rest_of(info, {"geodesic_distance", "euclidean_distance", "closest_goal_object_id"})
          : rest_of(info, {"geodesic_distance", "euclidean_distance"});
  ep.extra_json = rest_of(
      e, {"episode_id", "scene_id", "start_position", "start_rotation", "object_category", "info"});
  return ep;
}

ViewPoint parse_view_point(const json& v, const std::string& goal_ctx, size_t index) {
  const std::string ctx = goal_ctx + ": view point " + std::to_string(index);
  if (!v.is_object()) throw Error(ctx + ": must be an object, got " + describe(v));
  // onav keeps no other field of a view point: refuse one rather than drop it on write
  for (auto it = v.begin(); it != v.end(); ++it) {
    if (it.key() != "agent_state" && it.key() != "iou") {
      fail(ctx, in_quotes(it.key()),
           "is a field onav does not know (a view point has agent_state and iou)");
    }
  }
  const json& state = member(v, "agent_state", ctx);
  if (!state.is_object()) fail(ctx, "agent_state", "must be an object, got " + describe(state));
  for (auto it = state.begin(); it != state.end(); ++it) {
    if (it.key() != "position" && it.key() != "rotation") {
      fail(ctx, "agent_state." + it.key(),
           "is a field onav does not know (agent_state has position and rotation)");
    }
  }
  ViewPoint vp;
  const std::string state_ctx = ctx + ": agent_state";
  vp.position = get_floats<3>(state, "position", state_ctx);
  vp.rotation = get_rotation(state, "rotation", state_ctx);
  vp.iou = get_float(v, "iou", ctx);
  return vp;
}

GoalObject parse_goal(const json& g, const std::string& key_ctx, size_t index) {
  std::string ctx = key_ctx + " goal " + std::to_string(index);
  if (!g.is_object()) throw Error(ctx + ": must be an object, got " + describe(g));
  GoalObject goal;
  goal.object_id = static_cast<uint32_t>(get_int(member(g, "object_id", ctx), ctx, "object_id", 0,
                                                 std::numeric_limits<uint32_t>::max()));
  ctx += " (object_id " + std::to_string(goal.object_id) + ")";
  goal.object_name = get_string(g, "object_name", ctx);
  goal.object_category = get_string(g, "object_category", ctx);
  goal.position = get_floats<3>(g, "position", ctx);
  const json& vps = member(g, "view_points", ctx);
  if (!vps.is_array()) fail(ctx, "view_points", "must be an array, got " + describe(vps));
  goal.view_points.reserve(vps.size());
  for (size_t i = 0; i < vps.size(); ++i) {
    goal.view_points.push_back(parse_view_point(vps[i], ctx, i));
  }
  goal.extra_json =
      rest_of(g, {"object_id", "object_name", "object_category", "position", "view_points"});
  return goal;
}

// What one file holds; the per-scene layout merges several of these.
struct FilePart {
  Dataset data;
  json extra = json::object();
  bool has_scene_map = false;
};

FilePart parse_file(const json& top, const std::string& file) {
  FilePart part;
  Dataset& d = part.data;

  // the category maps; the newer scene key wins when a file has both (the other stays verbatim)
  if (auto it = top.find(kTaskMapKey); it != top.end()) {
    d.category_to_task_category_id = parse_category_map(*it, file, kTaskMapKey);
  }
  for (const char* key : {kAnnotationMapKey, kMp3dMapKey}) {
    auto it = top.find(key);
    if (it == top.end()) continue;
    d.category_to_scene_category_id = parse_category_map(*it, file, key);
    d.scene_category_key = key;
    part.has_scene_map = true;
    break;
  }

  // the episodes, in file order
  const json& episodes = member(top, "episodes", file);
  if (!episodes.is_array()) fail(file, "episodes", "must be an array, got " + describe(episodes));
  d.episodes.reserve(episodes.size());
  for (size_t i = 0; i < episodes.size(); ++i) {
    d.episodes.push_back(parse_episode(episodes[i], file, i));
  }

  // the goals, keyed "<scene basename>_<category>"
  if (auto it = top.find("goals_by_category"); it != top.end()) {
    if (!it->is_object()) {
      fail(file, "goals_by_category", "must be an object, got " + describe(*it));
    }
    for (auto g = it->begin(); g != it->end(); ++g) {
      const std::string key_ctx = file + ": goals_by_category[" + in_quotes(g.key()) + "]";
      if (!g->is_array()) throw Error(key_ctx + ": must be an array of goals, got " + describe(*g));
      std::vector<GoalObject>& goals = d.goals_by_category[g.key()];
      goals.reserve(g->size());
      for (size_t i = 0; i < g->size(); ++i) goals.push_back(parse_goal((*g)[i], key_ctx, i));
    }
  }

  // everything else, verbatim (the scene map under the other key too, when a file has both)
  const std::string scene_key = part.has_scene_map ? d.scene_category_key : "";
  for (auto it = top.begin(); it != top.end(); ++it) {
    const std::string& k = it.key();
    if (k != kTaskMapKey && k != scene_key && k != "episodes" && k != "goals_by_category") {
      part.extra[k] = it.value();
    }
  }
  return part;
}

// Adds a content file's part to the dataset read so far; the top-level file's maps and fields win.
void merge_part(FilePart part, const std::string& file,
                std::map<std::string, std::string>* goals_source, FilePart* into) {
  Dataset& d = into->data;
  for (Episode& e : part.data.episodes) d.episodes.push_back(std::move(e));
  for (auto& [key, goals] : part.data.goals_by_category) {
    auto [it, added] = goals_source->emplace(key, file);
    if (!added) {
      throw Error(file + ": goals_by_category[" + in_quotes(key) + "] is given again (first in " +
                  it->second + ")");
    }
    d.goals_by_category[key] = std::move(goals);
  }
  d.category_to_task_category_id.merge(part.data.category_to_task_category_id);
  if (!into->has_scene_map && part.has_scene_map) {
    d.scene_category_key = part.data.scene_category_key;
    into->has_scene_map = true;
  }
  d.category_to_scene_category_id.merge(part.data.category_to_scene_category_id);
  for (auto it = part.extra.begin(); it != part.extra.end(); ++it) {
    if (!into->extra.contains(it.key())) into->extra[it.key()] = it.value();
  }
}

// ---------------------------------------------------------------------------------------------
// serialising

// Where the JSON being built goes, for messages: a value that cannot be written (a non-finite
// number, an extra that is not a JSON object) is an error naming the file and the field.
struct Writer {
  const std::string& file;
};

// The shortest decimal that reads back as the same float, held as the double of that decimal
// so that nlohmann prints it as such (-6.59814f -> -6.59814, not -6.598139762878418).
json float_json(float f, const Writer& w, const std::string& what) {
  if (!std::isfinite(f)) throw Error(w.file + ": " + what + " is not finite, cannot write it");
  char buf[64];
  const auto printed = std::to_chars(buf, buf + sizeof buf, f);
  ONAV_CHECK(printed.ec == std::errc());
  double d = 0;
  const auto parsed = std::from_chars(buf, printed.ptr, d);
  ONAV_CHECK(parsed.ec == std::errc());
  return d;
}

template <typename Vec>
json floats_json(const Vec& v, const Writer& w, const std::string& what) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(float_json(v[i], w, what));
  return a;
}

json rotation_json(const Eigen::Quaternionf& q, const Writer& w, const std::string& what) {
  return floats_json(q.coeffs(), w, what);  // Eigen's coeffs() are [x, y, z, w], as the file
}

json extra_object(const std::string& extra, const Writer& w, const std::string& what) {
  if (extra.empty()) return json::object();
  json j = json::parse(extra, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    throw Error(w.file + ": " + what + " is not a JSON object: " + extra.substr(0, 80));
  }
  return j;
}

std::string episode_name(const Episode& e, size_t index) {
  return "episode " + std::to_string(index) + " (episode_id " + in_quotes(e.episode_id) + ")";
}

json episode_json(const Episode& e, size_t index, const Writer& w) {
  const std::string name = episode_name(e, index);
  // the fields onav does not interpret first, then its own over them
  json info = extra_object(e.info_extra_json, w, name + ": info_extra_json");
  info["geodesic_distance"] = float_json(e.geodesic_distance, w, name + ": geodesic_distance");
  info["euclidean_distance"] = float_json(e.euclidean_distance, w, name + ": euclidean_distance");
  if (e.closest_goal_object_id >= 0) info["closest_goal_object_id"] = e.closest_goal_object_id;
  json j = extra_object(e.extra_json, w, name + ": extra_json");
  j["episode_id"] = e.episode_id;
  j["scene_id"] = e.scene_id;
  j["start_position"] = floats_json(e.start_position, w, name + ": start_position");
  j["start_rotation"] = rotation_json(e.start_rotation, w, name + ": start_rotation");
  j["object_category"] = e.object_category;
  j["info"] = std::move(info);
  return j;
}

json goals_json(const std::string& key, const std::vector<GoalObject>& goals, const Writer& w) {
  json a = json::array();
  for (size_t i = 0; i < goals.size(); ++i) {
    const GoalObject& g = goals[i];
    const std::string name = "goals_by_category[" + in_quotes(key) + "] goal " + std::to_string(i);
    json vps = json::array();
    for (const ViewPoint& vp : g.view_points) {
      json state = json::object();
      state["position"] = floats_json(vp.position, w, name + ": view point position");
      state["rotation"] = rotation_json(vp.rotation, w, name + ": view point rotation");
      json v = json::object();
      v["agent_state"] = std::move(state);
      v["iou"] = float_json(vp.iou, w, name + ": view point iou");
      vps.push_back(std::move(v));
    }
    json j = extra_object(g.extra_json, w, name + ": extra_json");
    j["object_id"] = g.object_id;
    j["object_name"] = g.object_name;
    j["object_category"] = g.object_category;
    j["position"] = floats_json(g.position, w, name + ": position");
    j["view_points"] = std::move(vps);
    a.push_back(std::move(j));
  }
  return a;
}

// The top-level object: extras, the category maps, and the given episodes and goals keys.
json top_json(const Dataset& d, const std::vector<const Episode*>& episodes,
              const std::vector<size_t>& indices, const std::vector<std::string>& goal_keys,
              bool with_maps, const Writer& w) {
  json j = with_maps ? extra_object(d.extra_json, w, "extra_json") : json::object();
  if (with_maps) {
    j[kTaskMapKey] = d.category_to_task_category_id;
    j[d.scene_category_key.empty() ? kMp3dMapKey : d.scene_category_key] =
        d.category_to_scene_category_id;
  }
  json eps = json::array();
  for (size_t i = 0; i < episodes.size(); ++i) {
    eps.push_back(episode_json(*episodes[i], indices[i], w));
  }
  j["episodes"] = std::move(eps);
  json goals = json::object();
  for (const std::string& key : goal_keys) {
    goals[key] = goals_json(key, d.goals_by_category.at(key), w);
  }
  j["goals_by_category"] = std::move(goals);
  return j;
}

std::string dump(const json& j, const std::string& file) {
  try {
    return j.dump();
  } catch (const json::exception& e) {
    throw Error(file + ": cannot serialise the dataset: " + e.what());
  }
}

std::string basename_of(const std::string& scene_id) {
  const size_t slash = scene_id.find_last_of('/');
  return slash == std::string::npos ? scene_id : scene_id.substr(slash + 1);
}

// The content file of a scene: its basename without ".glb" ("x8F5xyUWy9e.glb" -> "x8F5xyUWy9e").
std::string content_stem(const std::string& basename) {
  constexpr std::string_view kGlb = ".glb";
  if (basename.size() > kGlb.size() && basename.ends_with(kGlb)) {
    return basename.substr(0, basename.size() - kGlb.size());
  }
  return basename;
}

bool ends_with_json_gz(const fs::path& p) { return p.filename().string().ends_with(".json.gz"); }

}  // namespace

std::string goals_key(const std::string& scene_id, const std::string& category) {
  return basename_of(scene_id) + "_" + category;
}

const std::vector<GoalObject>& goals_of(const Dataset& dataset, const Episode& episode) {
  static const std::vector<GoalObject> kNone;
  auto it = dataset.goals_by_category.find(goals_key(episode.scene_id, episode.object_category));
  return it == dataset.goals_by_category.end() ? kNone : it->second;
}

Dataset read_dataset(const fs::path& path) {
  const std::string file = path.string();
  FilePart top = parse_file(load_json(path), file);

  // the per-scene layout: empty episodes and a content/ folder beside the file
  const fs::path content = path.parent_path() / "content";
  std::error_code ec;
  if (top.data.episodes.empty() && fs::is_directory(content, ec)) {
    std::vector<fs::path> files;
    for (fs::directory_iterator it(content, ec), end; !ec && it != end; it.increment(ec)) {
      std::error_code type_ec;
      if (ends_with_json_gz(it->path()) && it->is_regular_file(type_ec)) {
        files.push_back(it->path());
      }
    }
    if (ec) throw Error(content.string() + ": cannot list the folder: " + ec.message());
    std::sort(files.begin(), files.end());
    // goals keys the top-level file gives count as given by it
    std::map<std::string, std::string> goals_source;
    for (const auto& [key, goals] : top.data.goals_by_category) goals_source.emplace(key, file);
    for (const fs::path& f : files) {
      const std::string name = f.string();
      merge_part(parse_file(load_json(f), name), name, &goals_source, &top);
    }
  }
  top.data.extra_json = top.extra.dump();
  return std::move(top.data);
}

void write_dataset(const Dataset& dataset, const fs::path& path, Layout layout) {
  const std::string file = path.string();
  const Writer w{file};
  std::vector<std::string> all_keys;
  for (const auto& [key, goals] : dataset.goals_by_category) all_keys.push_back(key);

  // one file: everything in it
  if (layout == Layout::kSingleFile) {
    std::vector<const Episode*> eps;
    std::vector<size_t> indices;
    for (size_t i = 0; i < dataset.episodes.size(); ++i) {
      eps.push_back(&dataset.episodes[i]);
      indices.push_back(i);
    }
    const json j = top_json(dataset, eps, indices, all_keys, true, w);
    write_file_atomically(path, gzip(dump(j, file), file), true);
    return;
  }

  // per scene: group the episodes by scene, in their order
  struct Content {
    std::vector<const Episode*> episodes;
    std::vector<size_t> indices;
    std::vector<std::string> goal_keys;
  };
  std::map<std::string, Content> contents;       // by content file stem
  std::map<std::string, std::string> basenames;  // scene basename -> content stem
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const Episode& e = dataset.episodes[i];
    const std::string base = basename_of(e.scene_id);
    const std::string stem = content_stem(base);
    if (stem.empty() || stem == "." || stem == "..") {
      throw Error(file + ": " + episode_name(e, i) + ": scene_id " + in_quotes(e.scene_id) +
                  " gives no name for its content file");
    }
    basenames[base] = stem;
    contents[stem].episodes.push_back(&e);
    contents[stem].indices.push_back(i);
  }

  // each goals key goes with the scene it names (the longest matching basename); a key that
  // names no scene of the episodes goes by its ".glb_" prefix, or else into the top-level file
  std::vector<std::string> top_keys;
  for (const std::string& key : all_keys) {
    std::string best;
    for (const auto& [base, stem] : basenames) {
      if (key.size() > base.size() + 1 && key.starts_with(base) && key[base.size()] == '_' &&
          base.size() > best.size()) {
        best = base;
      }
    }
    std::string stem;
    if (!best.empty()) {
      stem = basenames[best];
    } else if (const size_t at = key.find(".glb_"); at != std::string::npos && at > 0) {
      stem = key.substr(0, at);
    }
    if (stem.empty() || stem.find('/') != std::string::npos || stem == "." || stem == "..") {
      top_keys.push_back(key);
    } else {
      contents[stem].goal_keys.push_back(key);
    }
  }

  // every file serialised first, so that a value that cannot be written leaves no file half-done
  const fs::path dir = path.parent_path() / "content";
  std::vector<std::pair<fs::path, std::string>> files;
  std::set<fs::path> written;
  for (const auto& [stem, c] : contents) {
    const fs::path out = dir / (stem + ".json.gz");
    const Writer cw{out.string()};
    const json j = top_json(dataset, c.episodes, c.indices, c.goal_keys, false, cw);
    files.emplace_back(out, gzip(dump(j, cw.file), cw.file));
    written.insert(out.filename());
  }
  const std::string top = gzip(dump(top_json(dataset, {}, {}, top_keys, true, w), file), file);

  // the content files, then stale ones of an earlier write removed, then the top-level file
  for (const auto& [out, bytes] : files) write_file_atomically(out, bytes, true);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create the folder: " + ec.message());
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (ends_with_json_gz(it->path()) && !written.contains(it->path().filename())) {
      stale.push_back(it->path());
    }
  }
  if (ec) throw Error(dir.string() + ": cannot list the folder: " + ec.message());
  for (const fs::path& p : stale) {
    fs::remove(p, ec);
    if (ec) throw Error(p.string() + ": cannot remove this stale content file: " + ec.message());
  }
  write_file_atomically(path, top, true);
}

std::vector<std::string> validate(const Dataset& dataset) {
  std::vector<std::string> problems;
  std::set<std::pair<std::string, std::string>> seen;  // (scene_id, episode_id)
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const Episode& e = dataset.episodes[i];
    const std::string name = episode_name(e, i);
    // its goals: some, each with view points
    const std::vector<GoalObject>& goals = goals_of(dataset, e);
    if (goals.empty()) {
      problems.push_back(name + ": no goals for category " + in_quotes(e.object_category) +
                         " in scene " + in_quotes(e.scene_id) + " (goals_by_category has no " +
                         in_quotes(goals_key(e.scene_id, e.object_category)) + ")");
    }
    for (const GoalObject& g : goals) {
      if (g.view_points.empty()) {
        problems.push_back(name + ": goal object_id " + std::to_string(g.object_id) + " (" +
                           in_quotes(g.object_name) + ") of " +
                           in_quotes(goals_key(e.scene_id, e.object_category)) +
                           " has no view points");
      }
    }
    // its category has a task id
    if (!dataset.category_to_task_category_id.contains(e.object_category)) {
      problems.push_back(name + ": category " + in_quotes(e.object_category) +
                         " is missing from category_to_task_category_id");
    }
    // its start rotation is a unit quaternion
    const float norm = e.start_rotation.coeffs().norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0f) > 1e-3f) {
      problems.push_back(name + ": start_rotation is not a unit quaternion (norm " +
                         std::to_string(norm) + ")");
    }
    // its id is unique within its scene (habitat names an episode by scene and id)
    if (!seen.emplace(e.scene_id, e.episode_id).second) {
      problems.push_back(name + ": duplicate episode_id " + in_quotes(e.episode_id) + " in scene " +
                         in_quotes(e.scene_id));
    }
  }
  return problems;
}

DatasetCounts count(const Dataset& dataset) {
  DatasetCounts c;
  c.episodes = dataset.episodes.size();
  for (const Episode& e : dataset.episodes) {
    ++c.episodes_per_category[e.object_category];
    ++c.episodes_per_scene[e.scene_id];
  }
  for (const auto& [key, goals] : dataset.goals_by_category) {
    c.goal_instances += goals.size();
    for (const GoalObject& g : goals) c.view_points += g.view_points.size();
  }
  return c;
}

std::string dataset_hash(const Dataset& dataset) {
  // canonical order: scenes by scene_id, each scene's episodes in file order (what both layouts
  // agree on); keys sorted (nlohmann's object is a sorted map)
  std::vector<size_t> order(dataset.episodes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return dataset.episodes[a].scene_id < dataset.episodes[b].scene_id;
  });
  std::vector<const Episode*> eps;
  std::vector<size_t> indices;
  for (size_t i : order) {
    eps.push_back(&dataset.episodes[i]);
    indices.push_back(i);
  }
  std::vector<std::string> keys;
  for (const auto& [key, goals] : dataset.goals_by_category) keys.push_back(key);
  const Writer w{"dataset"};
  const std::string text = top_json(dataset, eps, indices, keys, true, w)
                               .dump(-1, ' ', false, json::error_handler_t::replace);

  // SHA-256, lower-case hex
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  ONAV_CHECK(EVP_Digest(text.data(), text.size(), md, &len, EVP_sha256(), nullptr) == 1);
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) {
    hex += kHex[md[i] >> 4];
    hex += kHex[md[i] & 15];
  }
  return hex;
}

}  // namespace onav::task
