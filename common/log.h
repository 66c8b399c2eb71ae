// A minimal leveled logger to stderr. Passed in where it matters (STYLE.md): components take a
// `const Log&` so tests can silence or capture it.
#pragma once

#include <functional>
#include <string>

namespace onav {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

class Log {
 public:
  using Sink = std::function<void(LogLevel, const std::string&)>;
  // A logger that writes "[onav LEVEL] message" lines to stderr at `min_level` and above.
  explicit Log(LogLevel min_level = LogLevel::kInfo);
  // A logger that hands every message to `sink`.
  explicit Log(Sink sink, LogLevel min_level = LogLevel::kDebug);

  void debug(const std::string& m) const { write(LogLevel::kDebug, m); }
  void info(const std::string& m) const { write(LogLevel::kInfo, m); }
  void warning(const std::string& m) const { write(LogLevel::kWarning, m); }
  void error(const std::string& m) const { write(LogLevel::kError, m); }
  void write(LogLevel level, const std::string& message) const;

  // A logger that drops everything (tests, benchmarks).
  static const Log& silent();
  // The process's default stderr logger at kInfo.
  static const Log& standard();

 private:
  Sink sink_;
  LogLevel min_level_;
};

}  // namespace onav
