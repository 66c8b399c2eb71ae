#include "server/service/leaderboard.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "common/check.h"
#include "common/duration.h"
#include "server/service/journal.h"

namespace onav::service {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The regularised incomplete beta function I_x(a, b) by its continued fraction (modified
// Lentz), with the symmetry I_x(a, b) = 1 - I_{1-x}(b, a) where the fraction converges slowly.
double beta_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < kEps) break;
  }
  return h;
}

double incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * beta_fraction(a, b, x) / a;
  return 1 - front * beta_fraction(b, a, 1 - x) / b;
}

std::string utc_date(const fs::path& file) {
  struct stat st{};
  if (::stat(file.c_str(), &st) != 0) return "?";
  return format_utc(st.st_mtime, "%Y-%m-%d %H:%M UTC");
}

std::string fixed(double v, int digits = 3) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string stat_cell(const Stat& s) { return fixed(s.mean) + " ± " + fixed(s.ci95); }

std::string p_text(double p) {
  if (p < 0.001) return "<0.001";
  return fixed(p);
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string md_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out;
}

}  // namespace

double student_t_p(double t, double df) {
  ONAV_CHECK(df > 0);
  if (!std::isfinite(t)) return 0;
  return incomplete_beta(df / 2, 0.5, df / (df + t * t));
}

PairedTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  ONAV_CHECK(a.size() == b.size());
  PairedTest r;
  r.n = a.size();
  if (r.n < 2) return r;
  double mean = 0;
  for (size_t i = 0; i < r.n; ++i) mean += a[i] - b[i];
  mean /= static_cast<double>(r.n);
  double ss = 0;
  for (size_t i = 0; i < r.n; ++i) ss += (a[i] - b[i] - mean) * (a[i] - b[i] - mean);
  const double sd = std::sqrt(ss / static_cast<double>(r.n - 1));
  r.mean_difference = mean;
  if (!(sd > 1e-12)) {
    r.p = std::abs(mean) < 1e-12 ? 1.0 : 0.0;
    return r;
  }
  r.p = student_t_p(mean / (sd / std::sqrt(static_cast<double>(r.n))), static_cast<double>(r.n - 1));
  return r;
}

double mcnemar_exact_p(int b, int c) {
  ONAV_CHECK(b >= 0 && c >= 0);
  const int n = b + c;
  if (n == 0) return 1;
  const int k = std::min(b, c);
  double tail = 0;
  for (int i = 0; i <= k; ++i)
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) - n * std::log(2.0));
  return std::min(1.0, 2 * tail);
}

LeaderboardEntry read_entry(const fs::path& run_dir) {
  LeaderboardEntry e;
  e.run_dir = run_dir;
  const fs::path results = run_dir / "results.json";
  std::ifstream in(results);
  if (!in) throw Error(results.string() + ": cannot read (not a finished run directory?)");
  try {
    const json r = json::parse(in);
    if (r.value("format", "") != "onav-results") throw Error(results.string() + ": not an onav results file");
    const json& id = r.at("identity");
    e.agent = id.at("agent").get<std::string>();
    e.mode = id.at("mode").get<std::string>();
    e.dataset_hash = id.at("dataset_hash").get<std::string>();
    e.dataset_path = id.at("dataset_path").get<std::string>();
    e.server_version = id.at("server_version").get<std::string>();
    e.entry = id.value("entry", std::string());
    if (r.contains("finished_at") && r["finished_at"].is_string()) {
      // "2026-12-25T14:10:00Z" as the table's "2026-12-25 14:10 UTC"
      const std::string t = r["finished_at"].get<std::string>();
      if (t.size() >= 16) e.date = t.substr(0, 10) + " " + t.substr(11, 5) + " UTC";
    }
    e.split_episodes = r.at("split_episodes").get<size_t>();
    e.complete = r.at("complete").get<bool>();
  } catch (const json::exception& x) {
    throw Error(results.string() + ": not an onav results file (" + x.what() + ")");
  }
  if (e.date.empty()) e.date = utc_date(results);  // a run from before finished_at: the file's time

  // the per-episode scores from the journal, read only
  const std::vector<EpisodeRecord> records = read_journal_records(run_dir);
  for (const EpisodeRecord& rec : records)
    e.scores[episode_key(rec.scene_id, rec.episode_id)] = {rec.failed ? 0.0 : rec.metrics.success,
                                                          rec.failed ? 0.0 : rec.metrics.spl};
  const Summary s = summarise(records);
  e.episodes = s.episodes;
  e.success = s.success;
  e.spl = s.spl;
  e.softspl = s.softspl;
  e.by_category = s.by_category;
  return e;
}

std::string entry_label(const LeaderboardEntry& e) {
  if (e.entry.empty() || e.entry == e.agent) return e.agent;
  return e.entry + " (" + e.agent + ")";
}

namespace {

// Throws onav::Error naming both runs when they are not of one split, one mode and one set of
// episodes (a paired test needs the same episodes).
void require_comparable(const LeaderboardEntry& e, const LeaderboardEntry& first) {
  const std::string pair = e.run_dir.string() + " and " + first.run_dir.string();
  if (e.dataset_hash != first.dataset_hash)
    throw Error(pair + " evaluated different splits (dataset hashes " + e.dataset_hash.substr(0, 12) + "... and " +
                first.dataset_hash.substr(0, 12) + "...): a leaderboard ranks one split");
  if (e.mode != first.mode)
    throw Error(pair + " ran in different modes (" + e.mode + " and " + first.mode + "): a leaderboard ranks one mode");
  std::set<std::string> a, b;
  for (const auto& [k, v] : e.scores) a.insert(k);
  for (const auto& [k, v] : first.scores) b.insert(k);
  if (a != b)
    throw Error(pair + " scored different episodes (" + std::to_string(a.size()) + " and " + std::to_string(b.size()) +
                " recorded): rank finished runs of the same episodes");
}

// `e` against `reference` on the same episodes: the paired t-test of SPL (e - reference) and
// McNemar's exact p of success.
void test_against(const LeaderboardEntry& reference, LeaderboardEntry* e) {
  std::vector<double> a, b;
  int only_reference = 0, only_this = 0;
  for (const auto& [key, score] : reference.scores) {
    const auto& mine = e->scores.at(key);
    a.push_back(score.second);
    b.push_back(mine.second);
    only_reference += score.first > 0.5 && mine.first <= 0.5;
    only_this += mine.first > 0.5 && score.first <= 0.5;
  }
  e->spl_test = paired_t_test(a, b);
  e->success_p = mcnemar_exact_p(only_reference, only_this);
}

}  // namespace

std::vector<LeaderboardEntry> rank(std::vector<LeaderboardEntry> entries) {
  if (entries.empty()) throw Error("no run directory to rank");
  for (const LeaderboardEntry& e : entries) require_comparable(e, entries.front());
  std::stable_sort(entries.begin(), entries.end(), [](const LeaderboardEntry& x, const LeaderboardEntry& y) {
    if (x.spl.mean != y.spl.mean) return x.spl.mean > y.spl.mean;
    return x.success.mean > y.success.mean;
  });
  const LeaderboardEntry& leader = entries.front();
  for (LeaderboardEntry& e : entries) {
    test_against(leader, &e);
    e.differs = &e != &leader && (e.spl_test.p < 0.05 || e.success_p < 0.05);
  }
  return entries;
}

BaselineComparison compare_to_baseline(const LeaderboardEntry& baseline, LeaderboardEntry candidate, double alpha) {
  if (!(alpha > 0 && alpha < 1)) throw Error("the significance level " + std::to_string(alpha) + " is not in (0, 1)");
  require_comparable(candidate, baseline);
  test_against(baseline, &candidate);
  BaselineComparison c;
  c.spl = candidate.spl_test;
  c.success_p = candidate.success_p;
  c.spl_difference = candidate.spl.mean - baseline.spl.mean;
  c.success_difference = candidate.success.mean - baseline.success.mean;
  c.spl_worse = c.spl_difference < 0 && c.spl.p < alpha;
  c.success_worse = c.success_difference < 0 && c.success_p < alpha;
  return c;
}

namespace {

// A split's episode file as a table names it: its last three path parts
// ("objectnav/val/val.json.gz"), not the path on the machine that ran it
std::string split_name(const std::string& dataset_path) {
  const fs::path p(dataset_path);
  std::vector<std::string> parts;
  for (const fs::path& part : p) {
    if (!part.empty() && part != "/") parts.push_back(part.string());
  }
  std::string out;
  for (size_t i = parts.size() > 3 ? parts.size() - 3 : 0; i < parts.size(); ++i)
    out += (out.empty() ? "" : "/") + parts[i];
  return out;
}

// every goal category any entry played, in name order
std::vector<std::string> categories_of(const std::vector<LeaderboardEntry>& ranked) {
  std::set<std::string> all;
  for (const LeaderboardEntry& e : ranked)
    for (const auto& [c, g] : e.by_category) all.insert(c);
  return {all.begin(), all.end()};
}

// success per category, one bar per entry: an SVG of its own (no script, no library)
std::string category_svg(const std::vector<LeaderboardEntry>& ranked) {
  const std::vector<std::string> cats = categories_of(ranked);
  const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
  const int label_w = 130, bar_h = 10, gap = 6, plot_w = 360;
  const int group_h = static_cast<int>(ranked.size()) * bar_h + gap;
  const int height = static_cast<int>(cats.size()) * group_h + 40 + static_cast<int>(ranked.size()) * 16;
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(label_w + plot_w + 60) +
                    "\" height=\"" + std::to_string(height) + "\" role=\"img\" aria-label=\"success per goal category\">\n";
  char buf[512];
  for (int tick = 0; tick <= 4; ++tick) {
    const double x = label_w + plot_w * tick / 4.0;
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"0\" x2=\"%.1f\" y2=\"%d\" stroke=\"#ddd\"/>"
                  "<text x=\"%.1f\" y=\"%d\" font-size=\"10\" text-anchor=\"middle\">%.2f</text>\n",
                  x, x, static_cast<int>(cats.size()) * group_h, x, static_cast<int>(cats.size()) * group_h + 12,
                  tick / 4.0);
    out += buf;
  }
  for (size_t c = 0; c < cats.size(); ++c) {
    const int y0 = static_cast<int>(c) * group_h;
    std::snprintf(buf, sizeof buf, "<text x=\"%d\" y=\"%d\" font-size=\"11\" text-anchor=\"end\">%s</text>\n",
                  label_w - 6, y0 + group_h / 2 + 3, html_escape(cats[c]).c_str());
    out += buf;
    for (size_t i = 0; i < ranked.size(); ++i) {
      const auto it = ranked[i].by_category.find(cats[c]);
      if (it == ranked[i].by_category.end()) continue;
      const GroupSummary& g = it->second;
      std::snprintf(buf, sizeof buf,
                    "<rect x=\"%d\" y=\"%d\" width=\"%.1f\" height=\"%d\" fill=\"%s\">"
                    "<title>%s, %s: success %.3f over %zu episodes</title></rect>\n",
                    label_w, y0 + static_cast<int>(i) * bar_h, plot_w * std::clamp(g.success.mean, 0.0, 1.0),
                    bar_h - 1, colours[i % 8], html_escape(entry_label(ranked[i])).c_str(),
                    html_escape(cats[c]).c_str(), g.success.mean, g.n);
      out += buf;
    }
  }
  for (size_t i = 0; i < ranked.size(); ++i) {
    const int y = static_cast<int>(cats.size()) * group_h + 30 + static_cast<int>(i) * 16;
    std::snprintf(buf, sizeof buf,
                  "<rect x=\"%d\" y=\"%d\" width=\"10\" height=\"10\" fill=\"%s\"/>"
                  "<text x=\"%d\" y=\"%d\" font-size=\"11\">%s</text>\n",
                  label_w, y - 9, colours[i % 8], label_w + 16, y, html_escape(entry_label(ranked[i])).c_str());
    out += buf;
  }
  return out + "</svg>\n";
}

}  // namespace

std::string leaderboard_markdown(const std::vector<LeaderboardEntry>& ranked) {
  ONAV_CHECK(!ranked.empty());
  const LeaderboardEntry& l = ranked.front();
  std::string out = "# Leaderboard: " + md_escape(split_name(l.dataset_path)) + " (" + l.mode + " mode, dataset sha256 " +
                    l.dataset_hash.substr(0, 16) + "..., " + std::to_string(l.episodes) + " episodes)\n\n";
  out += "Ranked by SPL; mean ± 95 % interval. p: against the leader on the same episodes (SPL: paired "
         "t-test; success: McNemar's exact test); **bold**: not significantly different from the leader "
         "(both p >= 0.05).\n\n";
  out += "| rank | agent | success | SPL | SoftSPL | p (SPL) | p (success) | episodes | date | onav | run |\n";
  out += "| ---: | --- | --- | --- | --- | ---: | ---: | ---: | --- | --- | --- |\n";
  int rank = 0;
  for (const LeaderboardEntry& e : ranked) {
    const std::string b = e.differs ? "" : "**";
    const bool leader = &e == &ranked.front();
    out += "| " + std::to_string(++rank) + " | " + b + md_escape(entry_label(e)) + b + " | " + b + stat_cell(e.success) + b +
           " | " + b + stat_cell(e.spl) + b + " | " + stat_cell(e.softspl) + " | " +
           (leader ? "-" : p_text(e.spl_test.p)) + " | " + (leader ? "-" : p_text(e.success_p)) + " | " +
           std::to_string(e.episodes) + (e.complete ? "" : " (incomplete)") + " | " + e.date + " | " +
           md_escape(e.server_version) + " | " + md_escape(e.run_dir.string()) + " |\n";
  }
  // success per goal category, an entry a column (n: that entry's episodes of the category)
  out += "\n## Success per goal category\n\n| category |";
  std::string rule = "| --- |";
  for (const LeaderboardEntry& e : ranked) {
    out += " " + md_escape(entry_label(e)) + " |";
    rule += " ---: |";
  }
  out += "\n" + rule + "\n";
  for (const std::string& c : categories_of(ranked)) {
    out += "| " + md_escape(c) + " |";
    for (const LeaderboardEntry& e : ranked) {
      const auto it = e.by_category.find(c);
      out += it == e.by_category.end() ? " - |"
                                       : " " + fixed(it->second.success.mean) + " (" + std::to_string(it->second.n) + ") |";
    }
    out += "\n";
  }
  return out;
}

std::string leaderboard_html(const std::vector<LeaderboardEntry>& ranked) {
  ONAV_CHECK(!ranked.empty());
  const LeaderboardEntry& l = ranked.front();
  std::string out = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>onav leaderboard</title>
<style>
body { font-family: sans-serif; margin: 2em; }
table { border-collapse: collapse; }
th, td { padding: 0.3em 0.8em; border-bottom: 1px solid #ccc; text-align: left; }
th { cursor: pointer; background: #f4f4f4; }
td { white-space: nowrap; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.same td.best { font-weight: bold; }
</style></head><body>
)";
  out += "<h1>onav leaderboard</h1>\n<p>" + html_escape(split_name(l.dataset_path)) + ", " + html_escape(l.mode) +
         " mode, dataset sha256 <code>" + html_escape(l.dataset_hash.substr(0, 16)) + "...</code>, " +
         std::to_string(l.episodes) +
         " episodes. Ranked by SPL; mean &plusmn; 95 % interval; p against the leader on the same episodes "
         "(SPL: paired t-test, success: McNemar's exact test); bold: not significantly different from the "
         "leader. Click a column header to sort.</p>\n";
  out += "<table id=\"board\"><thead><tr>";
  for (const char* h : {"rank", "agent", "success", "SPL", "SoftSPL", "p (SPL)", "p (success)", "episodes", "date",
                        "onav", "run"})
    out += std::string("<th>") + h + "</th>";
  out += "</tr></thead><tbody>\n";
  int rank = 0;
  for (const LeaderboardEntry& e : ranked) {
    const bool leader = &e == &ranked.front();
    const auto num = [](double sort, const std::string& text, const char* cls = "num") {
      return std::string("<td class=\"") + cls + "\" data-sort=\"" + fixed(sort, 6) + "\">" + text + "</td>";
    };
    out += std::string("<tr class=\"") + (e.differs ? "differs" : "same") + "\">";
    ++rank;
    out += num(rank, std::to_string(rank));
    out += "<td class=\"best\">" + html_escape(entry_label(e)) + "</td>";
    out += num(e.success.mean, html_escape(stat_cell(e.success)), "num best");
    out += num(e.spl.mean, html_escape(stat_cell(e.spl)), "num best");
    out += num(e.softspl.mean, html_escape(stat_cell(e.softspl)));
    out += num(leader ? 1.0 : e.spl_test.p, leader ? "-" : p_text(e.spl_test.p));
    out += num(leader ? 1.0 : e.success_p, leader ? "-" : p_text(e.success_p));
    out += num(static_cast<double>(e.episodes), std::to_string(e.episodes));
    out += "<td>" + html_escape(e.date) + "</td><td>" + html_escape(e.server_version) + "</td><td>" +
           html_escape(e.run_dir.string()) + "</td></tr>\n";
  }
  out += "</tbody></table>\n<h2>Success per goal category</h2>\n<figure id=\"categories\">\n" + category_svg(ranked) +
         "</figure>\n";
  out += R"(<script>
// sorting by a column: numbers by their data-sort value, text as text; a second click reverses
document.querySelectorAll('#board th').forEach(function (th, col) {
  th.addEventListener('click', function () {
    var body = document.querySelector('#board tbody');
    var rows = Array.prototype.slice.call(body.rows);
    var up = th.dataset.order !== 'up';
    th.dataset.order = up ? 'up' : 'down';
    rows.sort(function (a, b) {
      var x = a.cells[col], y = b.cells[col];
      var vx = x.dataset.sort !== undefined ? parseFloat(x.dataset.sort) : x.textContent;
      var vy = y.dataset.sort !== undefined ? parseFloat(y.dataset.sort) : y.textContent;
      var c = vx < vy ? -1 : vx > vy ? 1 : 0;
      return up ? c : -c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  });
});
</script>
</body></html>
)";
  return out;
}

std::string leaderboard_json(const std::vector<LeaderboardEntry>& ranked) {
  json out = json::array();
  const auto stat = [](const Stat& s) {
    return json{{"mean", s.mean}, {"ci95", std::isfinite(s.ci95) ? json(s.ci95) : json(nullptr)}};
  };
  for (const LeaderboardEntry& e : ranked) {
    json categories = json::object();
    for (const auto& [c, g] : e.by_category)
      categories[c] = {{"n", g.n}, {"success", stat(g.success)}, {"spl", stat(g.spl)}};
    out.push_back({{"agent", e.agent},
                   {"entry", e.entry},
                   {"by_category", categories},
                   {"run_dir", e.run_dir.string()},
                   {"mode", e.mode},
                   {"dataset_hash", e.dataset_hash},
                   {"episodes", e.episodes},
                   {"complete", e.complete},
                   {"success", stat(e.success)},
                   {"spl", stat(e.spl)},
                   {"softspl", stat(e.softspl)},
                   {"p_spl", e.spl_test.p},
                   {"p_success", e.success_p},
                   {"differs_from_leader", e.differs},
                   {"date", e.date},
                   {"server_version", e.server_version}});
  }
  return out.dump(2) + "\n";
}

}  // namespace onav::service
