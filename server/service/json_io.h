// JSON helpers of the run directory's files (journal, results, traces), private to
// onav_service_run (it names nlohmann; no public header includes it). Numbers: a float is
// written as the shortest decimal that reads back as the same float; a non-finite value as the
// string "inf", "-inf" or "nan" (JSON has no such numbers). Readers name the missing or
// mistyped field in their onav::Error.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/check.h"

namespace onav::service::json_io {

using nlohmann::json;

inline json non_finite(double v) {
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

inline json number(double v) { return std::isfinite(v) ? json(v) : non_finite(v); }

// the shortest decimal of `v` as a double, when it reads back as `v` through the double
// (it does but for pathological double roundings: then the float's exact value)
inline json number(float v) {
  if (!std::isfinite(v)) return non_finite(v);
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  ONAV_CHECK(r.ec == std::errc());
  *r.ptr = '\0';
  const double d = std::strtod(buf, nullptr);
  return static_cast<float>(d) == v ? json(d) : json(static_cast<double>(v));
}

inline json vec3(const Eigen::Vector3f& v) { return json::array({number(v.x()), number(v.y()), number(v.z())}); }

inline std::string type_of(const json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) return "an integer";
  if (j.is_number()) return "a number";
  return std::string(j.is_array() ? "an " : "a ") + j.type_name();
}

// `object[name]`; an onav::Error "<where>name is missing" when it is absent.
inline const json& field(const json& object, const char* name, const std::string& where) {
  if (!object.is_object()) throw Error(where + " must be an object, got " + type_of(object));
  const auto it = object.find(name);
  if (it == object.end()) throw Error(where + name + " is missing");
  return *it;
}

inline double to_double(const json& j, const std::string& what) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    if (s == "inf") return HUGE_VAL;
    if (s == "-inf") return -HUGE_VAL;
    if (s == "nan") return std::nan("");
  }
  throw Error(what + " must be a number (or \"inf\", \"-inf\", \"nan\"), got " +
              (j.is_string() ? "\"" + j.get<std::string>() + "\"" : type_of(j)));
}

inline double get_double(const json& o, const char* name, const std::string& where) {
  return to_double(field(o, name, where), where + name);
}

// a float field; a finite value beyond float's range is refused
inline float get_float(const json& o, const char* name, const std::string& where) {
  const double d = get_double(o, name, where);
  if (std::isfinite(d) && std::abs(d) > 3.4028234663852886e38) {
    throw Error(where + name + " is beyond float's range (" + std::to_string(d) + ")");
  }
  return static_cast<float>(d);
}

inline int64_t get_int(const json& o, const char* name, const std::string& where) {
  const json& j = field(o, name, where);
  if (!j.is_number_integer()) throw Error(where + name + " must be an integer, got " + type_of(j));
  return j.get<int64_t>();
}

inline int get_int32(const json& o, const char* name, const std::string& where) {
  const int64_t v = get_int(o, name, where);
  if (v < INT32_MIN || v > INT32_MAX) throw Error(where + name + " is out of range (" + std::to_string(v) + ")");
  return static_cast<int>(v);
}

inline bool get_bool(const json& o, const char* name, const std::string& where) {
  const json& j = field(o, name, where);
  if (!j.is_boolean()) throw Error(where + name + " must be a bool, got " + type_of(j));
  return j.get<bool>();
}

inline std::string get_string(const json& o, const char* name, const std::string& where) {
  const json& j = field(o, name, where);
  if (!j.is_string()) throw Error(where + name + " must be a string, got " + type_of(j));
  return j.get<std::string>();
}

inline Eigen::Vector3f to_vec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) {
    throw Error(what + " must be 3 numbers, got " +
                (j.is_array() ? "an array of " + std::to_string(j.size()) : type_of(j)));
  }
  Eigen::Vector3f v;
  for (int k = 0; k < 3; ++k) v[k] = static_cast<float>(to_double(j[static_cast<size_t>(k)], what));
  return v;
}

inline Eigen::Vector3f get_vec3(const json& o, const char* name, const std::string& where) {
  return to_vec3(field(o, name, where), where + name);
}

}  // namespace onav::service::json_io
