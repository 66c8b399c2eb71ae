#include "agent/policy/segmenter.h"

#include <nlohmann/json.hpp>

#include "common/check.h"

namespace onav::policy {

using nlohmann::json;

std::string to_json(const SegmenterOptions& o) {
  return json{{"backbone_depth", o.backbone_depth},
              {"num_classes", o.num_classes},
              {"base_channels", o.base_channels},
              {"input_height", o.input_height},
              {"input_width", o.input_width}}
      .dump();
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
  struct Key {
    const char* name;
    int* target;
    bool required;  // the keys added later keep their defaults when absent
  };
  for (const Key& k : {Key{"backbone_depth", &o.backbone_depth, true}, Key{"num_classes", &o.num_classes, true},
                       Key{"base_channels", &o.base_channels, false}, Key{"input_height", &o.input_height, false},
                       Key{"input_width", &o.input_width, false}}) {
    if (!j.contains(k.name)) {
      if (k.required) throw Error(source + ": the segmenter configuration lacks '" + k.name + "'");
      continue;
    }
    if (!j.at(k.name).is_number_integer())
      throw Error(source + ": the segmenter configuration's '" + k.name + "' is not an integer");
    *k.target = j.at(k.name).get<int>();
  }
  try {
    validate(o);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return o;
}

}  // namespace onav::policy
