// The one clock helper: spans between time points as seconds, how a span is printed, and a
// moment printed in UTC.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>

namespace onav {

// Seconds from `a` to `b` (negative when `b` is earlier).
template <class Clock, class Duration>
double seconds_between(std::chrono::time_point<Clock, Duration> a, std::chrono::time_point<Clock, Duration> b) {
  return std::chrono::duration<double>(b - a).count();
}

// A span rounded to whole seconds in its two largest units: "42s", "3m10s", "2h05m", "1d03h";
// negative spans print as "0s".
inline std::string format_duration(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[64];
  if (s < 60) std::snprintf(buf, sizeof buf, "%lds", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else if (s < 86400) std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s % 3600) / 60);
  else std::snprintf(buf, sizeof buf, "%ldd%02ldh", s / 86400, (s % 86400) / 3600);
  return buf;
}

// `t` in UTC by strftime's `format` ("%Y-%m-%dT%H:%M:%SZ", ...).
inline std::string format_utc(std::time_t t, const char* format) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

}  // namespace onav
