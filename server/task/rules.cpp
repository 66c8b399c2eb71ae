#include "server/task/rules.h"

#include "common/check.h"

namespace onav::task {

std::string_view action_name(Action action) {
  switch (action) {
    case Action::kStop: return "STOP";
    case Action::kMoveForward: return "MOVE_FORWARD";
    case Action::kTurnLeft: return "TURN_LEFT";
    case Action::kTurnRight: return "TURN_RIGHT";
    case Action::kLookUp: return "LOOK_UP";
    case Action::kLookDown: return "LOOK_DOWN";
  }
  return "?";
}

std::string_view mode_name(Mode mode) {
  switch (mode) {
    case Mode::kChallenge: return "challenge";
    case Mode::kGt: return "gt";
    case Mode::kTrain: return "train";
  }
  return "?";
}

std::optional<Mode> mode_from_name(std::string_view name) {
  for (Mode m : {Mode::kChallenge, Mode::kGt, Mode::kTrain}) {
    if (mode_name(m) == name) return m;
  }
  return std::nullopt;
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
  if (!(s.hfov > 0 && s.hfov < 3.14159f)) throw Error("task config: hfov must be in (0, pi) radians");
  if (!(s.max_depth > s.min_depth && s.min_depth >= 0)) throw Error("task config: need 0 <= min_depth < max_depth");
  if (config.mode == Mode::kChallenge && s.semantics) {
    throw Error("task config: challenge mode never sends ground-truth semantics");
  }
  if (config.mode != Mode::kTrain && r.sliding) {
    throw Error("task config: sliding is a training option; " + mode + " mode has sliding off");
  }
}

}  // namespace onav::task
