#include "common/log.h"

#include <cstdio>

namespace onav {

namespace {
const char* level_name(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarning: return "warning";
    case LogLevel::kError: return "error";
  }
  return "?";
}
}  // namespace

Log::Log(LogLevel min_level)
    : sink_([](LogLevel level, const std::string& m) {
        std::fprintf(stderr, "[onav %s] %s\n", level_name(level), m.c_str());
      }),
      min_level_(min_level) {}

Log::Log(Sink sink, LogLevel min_level) : sink_(std::move(sink)), min_level_(min_level) {}

void Log::write(LogLevel level, const std::string& message) const {
  if (level >= min_level_ && sink_) sink_(level, message);
}

const Log& Log::silent() {
  static const Log log(Sink{}, LogLevel::kError);
  return log;
}

const Log& Log::standard() {
  static const Log log(LogLevel::kInfo);
  return log;
}

}  // namespace onav
