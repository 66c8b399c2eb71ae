// onav's Python module (`onav._onav`, re-exported by python/onav/__init__.py): the client
// library (agent/client/env_client.h) for agents written in Python, and what the habitat
// compatibility package and onav-habitat-bridge are built on.
//
// Observations are numpy arrays in habitat's dtypes and shapes that VIEW the client's reply
// buffers (no copy): rgb (H, W, 3) uint8, depth (H, W, 1) float32, semantic (H, W) int32 (gt
// mode only), read-only. The next reset() or step() of the same client overwrites those
// buffers, so a caller that keeps a frame past its next call copies it (numpy.array(x)). The
// small sensors (objectgoal (1,) int64, compass (1,) float32, gps (2,) or (3,) float32) are
// fresh arrays. onav::Error becomes onav.Error with the same message; a blocking call releases
// the GIL while it waits for the server.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "agent/client/env_client.h"
#include "common/check.h"
#include "common/vocabulary.h"

namespace py = pybind11;

namespace onav::python {
namespace {

// An action as habitat's agents return it: an int (numpy integers convert through __index__),
// a name ("MOVE_FORWARD", numpy.str_ too), or {"action": either, "action_args": ...}; anything
// else is refused with its repr.
Action action_of(const py::handle& value, int num_actions) {
  if (py::isinstance<py::dict>(value)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(value);
    if (!d.contains("action"))
      throw Error("action " + py::cast<std::string>(py::repr(value)) + ": a dict action needs the key 'action'");
    return action_of(d["action"], num_actions);
  }
  if (py::isinstance<py::str>(value)) {
    const std::string name = py::cast<std::string>(value);
    const std::optional<Action> a = action_from_name(name);
    if (!a) throw Error("action '" + name + "' is not an action name (" + action_space(num_actions) + ")");
    if (!valid_action(static_cast<int>(*a), num_actions))
      throw Error("action '" + name + "' is outside this session's action space " + action_space(num_actions));
    return *a;
  }
  if (!py::isinstance<py::bool_>(value) && py::hasattr(value, "__index__")) {
    const long id = py::cast<long>(value.attr("__index__")());
    if (!valid_action(static_cast<int>(id), num_actions) || id != static_cast<int>(id))
      throw Error("action " + std::to_string(id) + " is outside this session's action space " +
                  action_space(num_actions));
    return static_cast<Action>(id);
  }
  throw Error("action " + py::cast<std::string>(py::repr(value)) +
              " is neither an action id nor an action name (" + action_space(num_actions) + ")");
}

py::dict session_dict(const SessionInfo& s) {
  py::dict d;
  d["session"] = s.session;
  d["server"] = s.server;
  d["protocol_version"] = s.protocol_version;
  d["mode"] = std::string(mode_name(s.mode));
  d["num_actions"] = s.num_actions;
  d["width"] = s.width;
  d["height"] = s.height;
  d["hfov"] = s.hfov;
  d["min_depth"] = s.min_depth;
  d["max_depth"] = s.max_depth;
  d["gps_size"] = s.gps_size;
  d["semantics"] = s.semantics;
  d["max_steps"] = s.max_steps;
  d["success_distance"] = s.success_distance;
  d["num_episodes"] = s.num_episodes;
  return d;
}

py::dict metrics_dict(const Metrics& m) {
  py::dict d;
  d["distance_to_goal"] = m.distance_to_goal;
  d["success"] = m.success;
  d["spl"] = m.spl;
  d["softspl"] = m.softspl;
  d["d0"] = m.d0;
  d["steps"] = m.steps;
  d["path_length"] = m.path_length;
  d["collisions"] = m.collisions;
  d["coverage_voxels"] = m.coverage_voxels;
  d["coverage_cells"] = m.coverage_cells;
  d["called_stop"] = m.called_stop;
  d["max_sge"] = m.max_sge;
  d["anomalies"] = m.anomalies;
  d["body_intersections"] = m.body_intersections;
  return d;
}

// a read-only numpy view of `data`, kept alive by `owner`
template <typename T>
py::array view(const T* data, std::vector<py::ssize_t> shape, const py::handle& owner) {
  py::array a(py::dtype::of<T>(), std::move(shape), data, owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

class PyEnvClient {
 public:
  PyEnvClient(double call_timeout_s, const std::string& security_dir) {
    client::ClientOptions o;
    o.call_timeout_s = call_timeout_s;
    o.wait_when_full = true;
    o.security_dir = security_dir;
    client_.emplace(o);
  }

  py::dict connect(uint32_t domain, const std::string& agent, double timeout_s) {
    py::gil_scoped_release released;
    const SessionInfo& s = client_->connect(domain, agent, timeout_s);
    py::gil_scoped_acquire held;
    return session_dict(s);
  }

  size_t num_episodes() {
    py::gil_scoped_release released;
    return client_->num_episodes();
  }

  bool reset() {
    py::gil_scoped_release released;
    return client_->reset();
  }

  bool step(const py::handle& action) {
    const Action a = action_of(action, client_->session().num_actions);
    py::gil_scoped_release released;
    return client_->step(a);
  }

  bool episode_over() {
    py::gil_scoped_release released;
    return client_->episode_over();
  }

  py::dict metrics() {
    Metrics m;
    {
      py::gil_scoped_release released;
      m = client_->metrics();
    }
    return metrics_dict(m);
  }

  void goodbye() {
    py::gil_scoped_release released;
    client_->goodbye();
  }

  void refuse(const std::string& reason) {
    py::gil_scoped_release released;
    client_->refuse(reason);
  }

  bool connected() const { return client_->connected(); }
  py::dict session() const { return session_dict(client_->session()); }

  py::dict episode() const {
    const EpisodeInfo& e = client_->episode();
    py::dict d;
    d["episode_id"] = e.episode_id;
    d["scene_id"] = e.scene_id;
    d["object_category"] = e.object_category;
    d["index"] = e.index;
    d["handle"] = e.handle;
    return d;
  }

  // the latest observation as habitat's sensors; `self` owns the buffers the images view
  static py::dict observation(const py::object& self) {
    const PyEnvClient& me = self.cast<const PyEnvClient&>();
    const Observation& o = me.client_->observation();
    if (o.width == 0) throw Error("observation: no episode has started (call reset first)");
    const py::ssize_t h = o.height, w = o.width;
    ONAV_CHECK(o.rgb.size() == static_cast<size_t>(h * w * 3) && o.depth.size() == static_cast<size_t>(h * w));
    py::dict d;
    d["rgb"] = view(o.rgb.data(), {h, w, 3}, self);
    d["depth"] = view(o.depth.data(), {h, w, 1}, self);
    if (!o.semantic.empty()) d["semantic"] = view(o.semantic.data(), {h, w}, self);
    py::array_t<int64_t> goal(1);
    goal.mutable_at(0) = o.objectgoal;
    d["objectgoal"] = goal;
    py::array_t<float> compass(1);
    compass.mutable_at(0) = o.compass;
    d["compass"] = compass;
    py::array_t<float> gps(o.gps_size);
    for (int i = 0; i < o.gps_size; ++i) gps.mutable_at(i) = o.gps[static_cast<size_t>(i)];
    d["gps"] = gps;
    return d;
  }

  // the address of the rgb buffer (tests: a view is no copy)
  uintptr_t rgb_address() const { return reinterpret_cast<uintptr_t>(client_->observation().rgb.data()); }

 private:
  std::optional<client::EnvClient> client_;
};

}  // namespace
}  // namespace onav::python

PYBIND11_MODULE(_onav, m) {
  using onav::python::PyEnvClient;
  m.doc() = "onav's client library: play an onav-server over DDS from Python";
  static py::exception<onav::Error> error(m, "Error");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const onav::Error& e) {
      error(e.what());
    }
  });
  m.def(
      "action_id",
      [](const py::handle& action, int num_actions) { return static_cast<int>(onav::python::action_of(action, num_actions)); },
      py::arg("action"), py::arg("num_actions") = 6,
      "an action as habitat's agents return it (an id, a name, numpy's too, or {\"action\": ...}) as its id");
  m.attr("ACTIONS") = py::make_tuple("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "LOOK_UP", "LOOK_DOWN");
  py::class_<PyEnvClient>(m, "EnvClient")
      .def(py::init<double, const std::string&>(), py::arg("call_timeout") = 60.0, py::arg("security") = "",
           "a client; `security` is an identity directory of onav-security add-agent (DDS Security)")
      .def("connect", &PyEnvClient::connect, py::arg("domain") = 0, py::arg("agent") = "python",
           py::arg("timeout") = 30.0, "open a session on the DDS domain's server: the session's info")
      .def("num_episodes", &PyEnvClient::num_episodes, "episodes the server can still serve")
      .def("reset", &PyEnvClient::reset, "start the next episode: False when none is left")
      .def("step", &PyEnvClient::step, py::arg("action"),
           "take an action (an id or a name): True when it ended the episode")
      .def("episode_over", &PyEnvClient::episode_over, "whether the current episode has ended (asks the server)")
      .def("metrics", &PyEnvClient::metrics, "the last ended episode's metrics")
      .def("goodbye", &PyEnvClient::goodbye, "close the session (an episode in flight is recorded failed)")
      .def("refuse", &PyEnvClient::refuse, py::arg("reason"),
           "close the session saying why this agent cannot play it")
      .def_property_readonly("connected", &PyEnvClient::connected)
      .def_property_readonly("session", &PyEnvClient::session, "the session's info (hello)")
      .def_property_readonly("episode", &PyEnvClient::episode, "the current episode's info (reset)")
      .def_property_readonly("observation", &PyEnvClient::observation,
                             "the latest observation as habitat's sensors (images view the reply: copy to keep)")
      .def_property_readonly("_rgb_address", &PyEnvClient::rgb_address);
}
