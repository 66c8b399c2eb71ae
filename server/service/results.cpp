#include "server/service/results.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <system_error>

#include "common/check.h"
#include "common/duration.h"
#include "common/file.h"
#include "server/service/json_io.h"

namespace onav::service {

namespace fs = std::filesystem;
using json_io::json;

namespace {

constexpr int kResultsVersion = 1;
constexpr int kTraceVersion = 1;

json stat_json(const Stat& s) {
  return {{"mean", json_io::number(s.mean)}, {"ci95", std::isnan(s.ci95) ? json() : json(s.ci95)}, {"n", s.n}};
}

json group_json(const GroupSummary& g) {
  return {{"n", g.n}, {"success", stat_json(g.success)}, {"spl", stat_json(g.spl)}, {"softspl", stat_json(g.softspl)}};
}

json config_json(const task::TaskConfig& c) {
  using json_io::number;
  const task::Rules& r = c.rules;
  const task::SensorSpec& s = c.sensors;
  return {{"mode", std::string(onav::mode_name(c.mode))},
          {"rules",
           {{"max_steps", r.max_steps},
            {"success_distance", number(r.success_distance)},
            {"num_actions", r.num_actions},
            {"forward_step", number(r.forward_step)},
            {"turn_angle", number(r.turn_angle)},
            {"tilt_angle", number(r.tilt_angle)},
            {"sliding", r.sliding},
            {"motion", std::string(task::motion_name(r.motion))},
            {"geodesic", std::string(task::geodesic_name(r.geodesic))}}},
          {"sensors",
           {{"width", s.width},
            {"height", s.height},
            {"hfov", number(s.hfov)},
            {"min_depth", number(s.min_depth)},
            {"max_depth", number(s.max_depth)},
            {"gps_3d", s.gps_3d},
            {"semantics", s.semantics}}}};
}

// per-episode values of a group, until they become a GroupSummary
struct Values {
  std::vector<double> success, spl, softspl;
  GroupSummary summary() const { return {success.size(), stat_of(success), stat_of(spl), stat_of(softspl)}; }
};

json quaternion_json(const Eigen::Quaternionf& q) {
  using json_io::number;
  return json::array({number(q.x()), number(q.y()), number(q.z()), number(q.w())});
}

json step_json(const task::TraceStep& t) {
  using json_io::number;
  return {{"step", t.step},
          {"action", std::string(onav::action_name(t.action))},
          {"position", json_io::vec3(t.position)},
          {"yaw", number(t.yaw)},
          {"pitch", number(t.pitch)},
          {"collided", t.collided},
          {"intersects", t.intersects},
          {"distance_to_goal", number(t.distance_to_goal)},
          {"sge", number(t.sge)},
          {"voxel_visits", t.voxel_visits},
          {"voxels", t.voxels},
          {"cells", t.cells}};
}

onav::Action action_from_name(const std::string& name, const std::string& where) {
  std::string names;
  for (int a = 0; a < 6; ++a) {
    const std::string_view n = onav::action_name(static_cast<onav::Action>(a));
    if (n == name) return static_cast<onav::Action>(a);
    names += (a > 0 ? ", " : "") + std::string(n);
  }
  throw Error(where + "action \"" + name + "\" is not one of " + names);
}

task::EpisodeSpec header_from_json(const json& h) {
  using namespace json_io;
  if (!h.is_object()) throw Error("the header must be a JSON object, got " + type_of(h));
  const json& format = field(h, "format", "");
  if (format != "onav-trace") throw Error("not an onav trace (format is " + format.dump() + ", not \"onav-trace\")");
  const int64_t version = get_int(h, "format_version", "");
  if (version != kTraceVersion) {
    throw Error("format_version " + std::to_string(version) + " is not " + std::to_string(kTraceVersion));
  }
  task::EpisodeSpec e;
  e.episode_id = get_string(h, "episode_id", "");
  e.scene_id = get_string(h, "scene_id", "");
  const json& start = field(h, "start", "");
  e.start.position = get_vec3(start, "position", "start.");
  const json& q = field(start, "rotation", "start.");
  if (!q.is_array() || q.size() != 4) throw Error("start.rotation must be 4 numbers [x, y, z, w]");
  e.start.rotation = Eigen::Quaternionf(
      static_cast<float>(to_double(q[3], "start.rotation")), static_cast<float>(to_double(q[0], "start.rotation")),
      static_cast<float>(to_double(q[1], "start.rotation")), static_cast<float>(to_double(q[2], "start.rotation")));
  e.goal_category = get_int32(h, "goal_category", "");
  const json& ids = field(h, "goal_object_ids", "");
  if (!ids.is_array()) throw Error("goal_object_ids must be an array, got " + type_of(ids));
  for (const json& id : ids) {
    if (!id.is_number_integer() || id.get<int64_t>() < 0 || id.get<int64_t>() > UINT32_MAX) {
      throw Error("goal_object_ids: " + id.dump() + " is not an instance id (0 .. 2^32 - 1)");
    }
    e.goal_object_ids.push_back(id.get<uint32_t>());
  }
  const json& vps = field(h, "view_points", "");
  if (!vps.is_array()) throw Error("view_points must be an array, got " + type_of(vps));
  for (size_t k = 0; k < vps.size(); ++k) e.view_points.push_back(to_vec3(vps[k], "view_points[" + std::to_string(k) + "]"));
  return e;
}

task::TraceStep step_from_json(const json& j) {
  using namespace json_io;
  if (!j.is_object()) throw Error("a step must be a JSON object, got " + type_of(j));
  task::TraceStep t;
  t.step = get_int32(j, "step", "");
  t.action = action_from_name(get_string(j, "action", ""), "");
  t.position = get_vec3(j, "position", "");
  t.yaw = get_float(j, "yaw", "");
  t.pitch = get_float(j, "pitch", "");
  t.collided = get_bool(j, "collided", "");
  t.intersects = j.contains("intersects") && get_bool(j, "intersects", "");
  t.distance_to_goal = get_float(j, "distance_to_goal", "");
  t.sge = get_float(j, "sge", "");
  t.voxel_visits = get_int32(j, "voxel_visits", "");
  t.voxels = get_int32(j, "voxels", "");
  t.cells = get_int32(j, "cells", "");
  return t;
}

}  // namespace

Stat stat_of(const std::vector<double>& values) {
  Stat s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.ci95 = 1.96 * std::sqrt(ss / static_cast<double>(s.n - 1)) / std::sqrt(static_cast<double>(s.n));
  }
  return s;
}

std::string stat_text(const Stat& s) {
  char buf[64];
  if (std::isnan(s.ci95)) std::snprintf(buf, sizeof buf, "%.3f +- n/a", s.mean);
  else std::snprintf(buf, sizeof buf, "%.3f +- %.3f", s.mean, s.ci95);
  return buf;
}

Summary summarise(const std::vector<EpisodeRecord>& records) {
  Summary sum;
  Values all;
  std::vector<double> distance;
  std::map<std::string, Values> by_category, by_scene;
  for (const EpisodeRecord& r : records) {
    // an episode cut short (failed) scores 0 on success, spl and softspl
    const double s = r.failed ? 0.0 : r.metrics.success;
    const double p = r.failed ? 0.0 : r.metrics.spl;
    const double q = r.failed ? 0.0 : r.metrics.softspl;
    for (Values* g : {&all, &by_category[r.category], &by_scene[r.scene_id]}) {
      g->success.push_back(s);
      g->spl.push_back(p);
      g->softspl.push_back(q);
    }
    if (std::isfinite(r.metrics.distance_to_goal)) distance.push_back(r.metrics.distance_to_goal);
    else ++sum.infinite_distances;
    sum.failed += r.failed ? 1 : 0;
    sum.unplayable += r.failure_mode == kUnplayable ? 1 : 0;
    std::string mode = r.failure_mode;
    if (mode.empty()) mode = r.failed ? "failed" : "unknown";
    ++sum.failure_modes[mode];
    ++sum.agents[r.agent];
    ++sum.servers[r.server];
    sum.anomalies += r.metrics.anomalies;
    sum.body_intersections += r.metrics.body_intersections;
    sum.wall_total += r.wall_seconds;
    sum.wall_max = std::max(sum.wall_max, r.wall_seconds);
  }
  sum.episodes = records.size();
  const GroupSummary g = all.summary();
  sum.success = g.success;
  sum.spl = g.spl;
  sum.softspl = g.softspl;
  sum.distance_to_goal = stat_of(distance);
  for (const auto& [k, v] : by_category) sum.by_category[k] = v.summary();
  for (const auto& [k, v] : by_scene) sum.by_scene[k] = v.summary();
  return sum;
}

namespace {

// When the run at `path` was finished: an earlier results.json's "finished_at" when that one
// was complete too (a server restarted on a finished run rewrites the file, not the date), now
// otherwise.
std::string finished_at(const fs::path& path) {
  std::ifstream in(path);
  if (in) {
    const json earlier = json::parse(in, nullptr, false);
    if (earlier.is_object() && earlier.value("complete", false) && earlier.contains("finished_at") &&
        earlier["finished_at"].is_string())
      return earlier["finished_at"].get<std::string>();
  }
  return format_utc(std::time(nullptr), "%Y-%m-%dT%H:%M:%SZ");
}

// results.json from its identity object and the records (write_results, merge_shards)
void write_results_json(const fs::path& path, json identity_json, size_t split_episodes, int journal_skipped_lines,
                        const std::vector<EpisodeRecord>& records, const json& extra) {
  const Summary sum = summarise(records);
  const bool complete = sum.episodes == split_episodes;
  json j;
  j["format"] = "onav-results";
  j["format_version"] = kResultsVersion;
  j["identity"] = std::move(identity_json);
  for (const auto& [k, v] : extra.items()) j[k] = v;
  j["episodes"] = sum.episodes;
  j["split_episodes"] = split_episodes;
  j["complete"] = complete;
  // the run's end (UTC), what a leaderboard dates it by: a copied run directory keeps it
  if (complete && !j.contains("finished_at")) j["finished_at"] = finished_at(path);
  j["failed_episodes"] = sum.failed;
  j["unplayable_episodes"] = sum.unplayable;
  j["journal_skipped_lines"] = journal_skipped_lines;
  j["success"] = stat_json(sum.success);
  j["spl"] = stat_json(sum.spl);
  j["softspl"] = stat_json(sum.softspl);
  j["distance_to_goal"] = stat_json(sum.distance_to_goal);
  j["distance_to_goal"]["infinite"] = sum.infinite_distances;
  j["by_category"] = json::object();
  for (const auto& [k, g] : sum.by_category) j["by_category"][k] = group_json(g);
  j["by_scene"] = json::object();
  for (const auto& [k, g] : sum.by_scene) j["by_scene"][k] = group_json(g);
  j["failure_modes"] = sum.failure_modes;
  j["agents"] = sum.agents;
  j["servers"] = sum.servers;
  j["anomalies"] = sum.anomalies;
  j["body_intersections"] = sum.body_intersections;
  j["wall_seconds"] = {
      {"total", json_io::number(sum.wall_total)},
      {"mean", json_io::number(records.empty() ? 0.0 : sum.wall_total / static_cast<double>(records.size()))},
      {"max", json_io::number(sum.wall_max)}};
  write_file_atomically(path, j.dump(1, ' ', false, json::error_handler_t::replace) + "\n", true);
}

}  // namespace

void write_results(const fs::path& path, const RunIdentity& identity, const std::vector<EpisodeRecord>& records) {
  json id = {{"dataset_path", identity.dataset_path},
             {"dataset_hash", identity.dataset_hash},
             {"server_version", identity.server_version},
             {"mode", identity.mode},
             {"agent", identity.agent},
             {"config", config_json(identity.config)}};
  if (!identity.entry.empty()) id["entry"] = identity.entry;
  json extra = json::object();
  if (identity.shard) {
    extra["shard"] = {{"index", identity.shard->index},
                      {"count", identity.shard->count},
                      {"first_episode", identity.shard->first_episode},
                      {"split_episodes", identity.shard->split_episodes}};
  }
  write_results_json(path, std::move(id), identity.split_episodes, identity.journal_skipped_lines, records, extra);
}

size_t merge_shards(const std::vector<fs::path>& shard_dirs, const fs::path& out_dir) {
  if (shard_dirs.empty()) throw Error("no shard run directory to merge");
  struct ShardRun {
    fs::path dir;
    json results;
    size_t index = 0, count = 0, first = 0, episodes = 0, split_episodes = 0;
  };
  std::vector<ShardRun> shards;
  for (const fs::path& dir : shard_dirs) {
    const fs::path file = dir / "results.json";
    std::ifstream in(file);
    if (!in) throw Error(file.string() + ": cannot read (not a finished run directory?)");
    ShardRun s;
    s.dir = dir;
    try {
      s.results = json::parse(in);
      if (s.results.value("format", "") != "onav-results") throw Error(file.string() + ": not an onav results file");
      if (!s.results.contains("shard"))
        throw Error(file.string() + ": not a shard's run (onav-server --shard i/N writes one)");
      const json& sh = s.results.at("shard");
      s.index = sh.at("index").get<size_t>();
      s.count = sh.at("count").get<size_t>();
      s.first = sh.at("first_episode").get<size_t>();
      s.split_episodes = sh.at("split_episodes").get<size_t>();
      s.episodes = s.results.at("split_episodes").get<size_t>();
      if (!s.results.at("complete").get<bool>())
        throw Error(dir.string() + ": shard " + std::to_string(s.index) + "/" + std::to_string(s.count) +
                    " is not finished (" + std::to_string(s.results.at("episodes").get<size_t>()) + " of " +
                    std::to_string(s.episodes) + " episodes recorded)");
    } catch (const json::exception& x) {
      throw Error(file.string() + ": not an onav results file (" + x.what() + ")");
    }
    shards.push_back(std::move(s));
  }
  std::sort(shards.begin(), shards.end(), [](const ShardRun& a, const ShardRun& b) { return a.index < b.index; });
  const ShardRun& first = shards.front();
  json identity = first.results.at("identity");
  const auto same_run = [](json a, json b) {
    a.erase("agent");
    b.erase("agent");
    return a == b;
  };
  std::set<std::string> agents;
  for (size_t i = 0; i < shards.size(); ++i) {
    const ShardRun& s = shards[i];
    const std::string name = s.dir.string() + " (shard " + std::to_string(s.index) + "/" + std::to_string(s.count) + ")";
    if (s.count != first.count || s.split_episodes != first.split_episodes)
      throw Error(name + " and " + first.dir.string() + " are shards of different splittings (" +
                  std::to_string(s.count) + " and " + std::to_string(first.count) + " shards)");
    if (!same_run(s.results.at("identity"), identity))
      throw Error(name + " and " + first.dir.string() +
                  " are not of one run: their split, mode, configuration or server version differ");
    if (i > 0 && s.index == shards[i - 1].index)
      throw Error(name + " and " + shards[i - 1].dir.string() + " are the same shard: an overlap");
    if (i > 0 && s.index == shards[i - 1].index + 1 && s.first != shards[i - 1].first + shards[i - 1].episodes)
      throw Error(name + " starts at episode " + std::to_string(s.first) + ", not where shard " +
                  std::to_string(shards[i - 1].index) + " ends (" +
                  std::to_string(shards[i - 1].first + shards[i - 1].episodes) + ")");
    const std::string agent = s.results.at("identity").at("agent").get<std::string>();
    for (size_t a = 0, b; a < agent.size(); a = b + 1) {
      b = agent.find(',', a);
      if (b == std::string::npos) b = agent.size();
      if (b > a) agents.insert(agent.substr(a, b - a));
    }
  }
  for (size_t i = 0; i < first.count; ++i) {
    if (i >= shards.size() || shards[i].index != i)
      throw Error("shard " + std::to_string(i) + "/" + std::to_string(first.count) +
                  " is missing among the " + std::to_string(shards.size()) + " run directories: a gap");
  }
  if (shards.size() != first.count)
    throw Error(std::to_string(shards.size()) + " run directories for " + std::to_string(first.count) + " shards");

  std::vector<EpisodeRecord> records;
  std::map<std::string, std::string> owner;  // episode key -> its shard's directory
  size_t expected = 0;
  for (const ShardRun& s : shards) {
    expected += s.episodes;
    for (EpisodeRecord& r : read_journal_records(s.dir)) {
      const std::string key = episode_key(r.scene_id, r.episode_id);
      const auto [it, fresh] = owner.emplace(key, s.dir.string());
      if (!fresh) throw Error("episode " + r.episode_id + " of " + r.scene_id + " is in both " + it->second + " and " +
                              s.dir.string() + ": an overlap");
      records.push_back(std::move(r));
    }
  }
  if (expected != first.split_episodes)
    throw Error("the shards hold " + std::to_string(expected) + " episodes of a split of " +
                std::to_string(first.split_episodes) + ": a gap");

  if (fs::exists(out_dir / "episodes.jsonl"))
    throw Error((out_dir / "episodes.jsonl").string() + " exists: merge into a new directory");
  fs::create_directories(out_dir);
  std::string journal;
  for (const EpisodeRecord& r : records) journal += record_to_json(r) + "\n";
  write_file_atomically(out_dir / "episodes.jsonl", journal, true);
  std::string agent;
  for (const std::string& a : agents) agent += (agent.empty() ? "" : ",") + a;
  identity["agent"] = agent;
  json extra = json::object();
  extra["merged_from"] = json::array();
  for (const ShardRun& s : shards) extra["merged_from"].push_back(fs::absolute(s.dir).lexically_normal().string());
  int skipped = 0;
  for (const ShardRun& s : shards) skipped += s.results.value("journal_skipped_lines", 0);
  // the merged run ended when its last shard did (ISO 8601 strings order as times)
  std::string last;
  for (const ShardRun& s : shards) last = std::max(last, s.results.value("finished_at", std::string()));
  if (!last.empty()) extra["finished_at"] = last;
  write_results_json(out_dir / "results.json", identity, first.split_episodes, skipped, records, extra);
  return records.size();
}

namespace {

double number_of(const json& j) {
  if (j.is_number()) return j.get<double>();
  return j.is_string() && j.get<std::string>() == "inf" ? HUGE_VAL : std::nan("");
}

Stat stat_from(const json& s) {
  Stat out;
  out.mean = number_of(s.at("mean"));
  out.ci95 = s.at("ci95").is_null() ? std::nan("") : number_of(s.at("ci95"));
  out.n = s.at("n").get<size_t>();
  return out;
}

std::string printf_line(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string printf_line(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}

}  // namespace

std::string results_table(fs::path path) {
  if (fs::is_directory(path)) path /= "results.json";
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot read (is the run finished?)");
  std::string out;
  try {
    const json r = json::parse(in);
    const json& id = r.at("identity");
    out += printf_line("run %s: %s, %d of %d episodes%s, agent %s, server %s\n", path.parent_path().string().c_str(),
                       id.at("mode").get<std::string>().c_str(), r.at("episodes").get<int>(),
                       r.at("split_episodes").get<int>(), r.at("complete").get<bool>() ? "" : " (incomplete)",
                       id.at("agent").get<std::string>().c_str(), id.at("server_version").get<std::string>().c_str());
    out += printf_line("dataset %s (sha256 %.16s...)\n", id.at("dataset_path").get<std::string>().c_str(),
                       id.at("dataset_hash").get<std::string>().c_str());
    out += printf_line("\n%-18s %4s  %-15s  %-15s  %-15s\n", "category", "n", "success", "spl", "softspl");
    for (const auto& [category, g] : r.at("by_category").items()) {
      out += printf_line("%-18s %4d  %-15s  %-15s  %-15s\n", category.c_str(), g.at("n").get<int>(),
                         stat_text(stat_from(g.at("success"))).c_str(), stat_text(stat_from(g.at("spl"))).c_str(),
                         stat_text(stat_from(g.at("softspl"))).c_str());
    }
    out += printf_line("%-18s %4d  %-15s  %-15s  %-15s\n", "all", r.at("episodes").get<int>(),
                       stat_text(stat_from(r.at("success"))).c_str(), stat_text(stat_from(r.at("spl"))).c_str(),
                       stat_text(stat_from(r.at("softspl"))).c_str());
    out += printf_line("\ndistance_to_goal %s m (%d unreachable), %d failed episodes (agent lost, left, hung; %d "
                       "unplayable)\n",
                       stat_text(stat_from(r.at("distance_to_goal"))).c_str(),
                       r.at("distance_to_goal").at("infinite").get<int>(), r.at("failed_episodes").get<int>(),
                       r.value("unplayable_episodes", 0));
    std::string modes;
    for (const auto& [mode, n] : r.at("failure_modes").items()) {
      modes += (modes.empty() ? "" : ", ") + mode + " " + std::to_string(n.get<int>());
    }
    out += "failure modes: " + modes + "\n";
  } catch (const json::exception& e) {
    throw Error(path.string() + ": not an onav results file (" + e.what() + ")");
  }
  return out;
}

std::string progress_line(size_t done, size_t total, double mean_success, double mean_spl, double elapsed_seconds) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%zu/%zu episodes", done, total);
  std::string line = buf;
  if (done == 0) return line;
  std::snprintf(buf, sizeof buf, ", success %.3f spl %.3f", mean_success, mean_spl);
  line += buf;
  if (!(elapsed_seconds > 0)) return line;
  // the rate so far, per second or, when slow, per minute
  const double rate = static_cast<double>(done) / elapsed_seconds;
  if (rate >= 0.1) std::snprintf(buf, sizeof buf, ", %.1f episodes/s", rate);
  else std::snprintf(buf, sizeof buf, ", %.1f episodes/min", rate * 60);
  line += buf;
  const double remaining = done >= total ? 0.0 : static_cast<double>(total - done) / rate;
  return line + ", ETA " + format_duration(remaining);
}

void write_trace(const fs::path& path, const task::EpisodeSpec& episode, const std::vector<task::TraceStep>& trace) {
  json view_points = json::array();
  for (const Eigen::Vector3f& v : episode.view_points) view_points.push_back(json_io::vec3(v));
  const json header = {{"format", "onav-trace"},
                       {"format_version", kTraceVersion},
                       {"episode_id", episode.episode_id},
                       {"scene_id", episode.scene_id},
                       {"start", {{"position", json_io::vec3(episode.start.position)},
                                  {"rotation", quaternion_json(episode.start.rotation)}}},
                       {"goal_category", episode.goal_category},
                       {"goal_object_ids", episode.goal_object_ids},
                       {"view_points", view_points},
                       {"steps", trace.size()}};
  std::string text = header.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  for (const task::TraceStep& t : trace) text += step_json(t).dump() + "\n";
  write_file_atomically(path, text, true);
}

TraceFile read_trace(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open (" + std::error_code(errno, std::generic_category()).message() + ")");
  TraceFile file;
  std::string line;
  int line_no = 0;
  int64_t expected_steps = -1;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = path.string() + ":" + std::to_string(line_no) + ": ";
    try {
      json j;
      try {
        j = json::parse(line);
      } catch (const json::parse_error& e) {
        throw Error(std::string("invalid JSON: ") + e.what());
      }
      if (line_no == 1) {
        file.episode = header_from_json(j);
        expected_steps = json_io::get_int(j, "steps", "");
        continue;
      }
      task::TraceStep t = step_from_json(j);
      const int expected = static_cast<int>(file.steps.size()) + 1;
      if (t.step != expected) {
        throw Error("step " + std::to_string(t.step) + " where step " + std::to_string(expected) + " was due");
      }
      file.steps.push_back(t);
    } catch (const Error& e) {
      throw Error(where + e.what());
    }
  }
  if (in.bad()) throw Error(path.string() + ": cannot read");
  if (line_no == 0) throw Error(path.string() + ": empty (no header line)");
  if (expected_steps != static_cast<int64_t>(file.steps.size())) {
    throw Error(path.string() + ": the header says " + std::to_string(expected_steps) + " steps, the file has " +
                std::to_string(file.steps.size()));
  }
  return file;
}

}  // namespace onav::service
