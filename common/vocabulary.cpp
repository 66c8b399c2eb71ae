#include "common/vocabulary.h"

namespace onav {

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

std::optional<Action> action_from_name(std::string_view name) {
  for (int a = 0; a < kMaxActions; ++a) {
    if (action_name(static_cast<Action>(a)) == name) return static_cast<Action>(a);
  }
  return std::nullopt;
}

std::string action_space(int num_actions) {
  std::string s = "0.." + std::to_string(num_actions - 1) + " (";
  for (int a = 0; a < num_actions; ++a) {
    if (a > 0) s += ", ";
    s += std::to_string(a) + " " + std::string(action_name(static_cast<Action>(a)));
  }
  return s + ")";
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

}  // namespace onav
