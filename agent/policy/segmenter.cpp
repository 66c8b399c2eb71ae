#include "agent/policy/segmenter.h"

#include <nlohmann/json.hpp>

#include "common/check.h"

namespace onav::policy {

using nlohmann::json;

std::string to_json(const SegmenterOptions& o) {
  return json{{"backbone_depth", o.backbone_depth}, {"num_classes", o.num_classes}}.dump();
}

SegmenterOptions segmenter_options_from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(source + ": the segmenter configuration is not JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(source + ": the segmenter configuration is not a JSON object");
  SegmenterOptions o;
  for (const auto& [key, target] : {std::pair<const char*, int*>{"backbone_depth", &o.backbone_depth},
                                    std::pair<const char*, int*>{"num_classes", &o.num_classes}}) {
    if (!j.contains(key)) throw Error(source + ": the segmenter configuration lacks '" + key + "'");
    if (!j.at(key).is_number_integer())
      throw Error(source + ": the segmenter configuration's '" + key + "' is not an integer");
    *target = j.at(key).get<int>();
  }
  try {
    validate(o);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return o;
}

}  // namespace onav::policy
