#include "server/task/rules.h"

#include <numbers>

#include "common/check.h"

namespace onav::task {

SessionInfo session_info(const TaskConfig& config) {
  SessionInfo s;
  s.mode = config.mode;
  s.num_actions = config.rules.num_actions;
  s.width = config.sensors.width;
  s.height = config.sensors.height;
  s.hfov = config.sensors.hfov;
  s.min_depth = config.sensors.min_depth;
  s.max_depth = config.sensors.max_depth;
  s.gps_size = config.sensors.gps_3d ? 3 : 2;
  // challenge mode never sends ground truth, whatever the configuration says
  s.semantics = config.sensors.semantics && config.mode != Mode::kChallenge;
  s.max_steps = config.rules.max_steps;
  s.success_distance = config.rules.success_distance;
  return s;
}

std::string_view motion_name(Motion m) {
  return m == Motion::kPhysics ? "physics" : "habitat";
}

std::string_view geodesic_name(Geodesic g) {
  return g == Geodesic::kExact ? "exact" : "habitat";
}

Motion parse_motion(std::string_view name) {
  if (name == "habitat") return Motion::kHabitat;
  if (name == "physics") return Motion::kPhysics;
  throw Error("motion: unknown value '" + std::string(name) + "' (habitat, physics)");
}

Geodesic parse_geodesic(std::string_view name) {
  if (name == "habitat") return Geodesic::kHabitat;
  if (name == "exact") return Geodesic::kExact;
  throw Error("geodesic: unknown value '" + std::string(name) + "' (habitat, exact)");
}

TaskConfig config_for(Mode mode) {
  TaskConfig c;
  c.mode = mode;
  switch (mode) {
    case Mode::kChallenge:
      break;
    case Mode::kGt:
      c.sensors.semantics = true;
      break;
    case Mode::kTrain:
      c.sensors.width = 320;
      c.sensors.height = 240;
      c.sensors.semantics = true;
      c.sensors.gps_3d = true;
      c.rules.geodesic = Geodesic::kExact;
      break;
  }
  return c;
}

void check(const TaskConfig& config) {
  const Rules& r = config.rules;
  const SensorSpec& s = config.sensors;
  const std::string mode(mode_name(config.mode));
  if (r.num_actions != 4 && r.num_actions != 6) {
    throw Error("task config: num_actions must be 4 or 6, got " + std::to_string(r.num_actions));
  }
  if (r.max_steps < 1) throw Error("task config: max_steps must be positive, got " + std::to_string(r.max_steps));
  if (!(r.success_distance > 0)) throw Error("task config: success_distance must be positive");
  if (!(r.forward_step > 0)) throw Error("task config: forward_step must be positive");
  if (!(r.turn_angle > 0) || !(r.tilt_angle > 0)) throw Error("task config: turn and tilt angles must be positive");
  if (s.width < 1 || s.height < 1) {
    throw Error("task config: sensor size must be positive, got " + std::to_string(s.width) + "x" +
                std::to_string(s.height));
  }
  if (!(s.hfov > 0 && s.hfov < std::numbers::pi_v<float>)) throw Error("task config: hfov must be in (0, pi) radians");
  if (!(s.max_depth > s.min_depth && s.min_depth >= 0)) throw Error("task config: need 0 <= min_depth < max_depth");
  if (config.mode == Mode::kChallenge && s.semantics) {
    throw Error("task config: challenge mode never sends ground-truth semantics");
  }
  if (config.mode != Mode::kTrain && r.sliding) {
    throw Error("task config: sliding is a training option; " + mode + " mode has sliding off");
  }
  if (config.mode != Mode::kTrain && r.motion != Motion::kHabitat) {
    throw Error("task config: motion 'physics' is a training option; " + mode +
                " mode moves as habitat did");
  }
  if (config.mode == Mode::kChallenge && r.geodesic != Geodesic::kHabitat) {
    throw Error("task config: geodesic 'exact' is not the challenge's; challenge mode computes "
                "it as habitat did");
  }
}

}  // namespace onav::task
