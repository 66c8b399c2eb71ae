#include "server/sim/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/check.h"

// EGL_NV_device_cuda (not in every eglext.h)
#ifndef EGL_CUDA_DEVICE_NV
#define EGL_CUDA_DEVICE_NV 0x323A
#endif

namespace onav::sim {

namespace {

const char* egl_error_name(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "unknown EGL error";
  }
}

// "eglInitialize failed on mesa-surfaceless: EGL error 0x3001 (EGL_NOT_INITIALIZED)"
[[noreturn]] void throw_egl(const std::string& call, const std::string& platform) {
  const EGLint code = eglGetError();
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%04X", static_cast<unsigned>(code));
  throw Error("renderer: " + call + " failed on " + platform + ": EGL error " + hex + " (" +
              egl_error_name(code) + ")");
}

// whether the space-separated extension list holds `name` as a whole token
bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const size_t end = std::min(rest.find(' '), rest.size());
    if (rest.substr(0, end) == name) return true;
    rest.remove_prefix(std::min(end + 1, rest.size()));
  }
  return false;
}

template <typename Fn>
Fn load(const char* name) {
  return reinterpret_cast<Fn>(eglGetProcAddress(name));
}

// EGL displays are not reference counted (eglTerminate ends them for every user in the
// process) and eglGetPlatformDisplayEXT hands every caller the same one: count our users
class DisplayRegistry {
 public:
  static DisplayRegistry& get() {
    static DisplayRegistry registry;
    return registry;
  }
  // initializes `display` on its first use; returns the EGL version
  std::pair<EGLint, EGLint> acquire(EGLDisplay display, const std::string& platform) {
    std::lock_guard<std::mutex> lock(mutex_);
    EGLint major = 0, minor = 0;
    if (eglInitialize(display, &major, &minor) != EGL_TRUE) throw_egl("eglInitialize", platform);
    ++users_[display];
    return {major, minor};
  }
  void release(EGLDisplay display) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = users_.find(display);
    ONAV_CHECK(it != users_.end() && it->second > 0);
    if (--it->second == 0) {
      users_.erase(it);
      eglTerminate(display);
    }
  }

 private:
  std::mutex mutex_;
  std::unordered_map<EGLDisplay, int> users_;
};

struct CudaDevice {
  int cuda_index = -1;
  EGLDeviceEXT device = EGL_NO_DEVICE_EXT;
};

// the EGL devices that map to a CUDA device, by CUDA index; also how many devices EGL listed
std::vector<CudaDevice> nvidia_devices(const char* client_extensions, int* listed) {
  *listed = 0;
  std::vector<CudaDevice> found;
  if (!has_extension(client_extensions, "EGL_EXT_device_enumeration") ||
      !has_extension(client_extensions, "EGL_EXT_device_query") ||
      !has_extension(client_extensions, "EGL_EXT_platform_device")) {
    return found;
  }
  auto query_devices = load<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
  auto query_string = load<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
  auto query_attrib = load<PFNEGLQUERYDEVICEATTRIBEXTPROC>("eglQueryDeviceAttribEXT");
  if (!query_devices || !query_string || !query_attrib) return found;

  // list every device, keep those with EGL_NV_device_cuda
  EGLint count = 0;
  if (query_devices(0, nullptr, &count) != EGL_TRUE || count <= 0) return found;
  std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
  if (query_devices(count, devices.data(), &count) != EGL_TRUE) return found;
  devices.resize(static_cast<size_t>(count));
  *listed = count;
  for (EGLDeviceEXT device : devices) {
    if (!has_extension(query_string(device, EGL_EXTENSIONS), "EGL_NV_device_cuda")) continue;
    EGLAttrib index = -1;
    if (query_attrib(device, EGL_CUDA_DEVICE_NV, &index) != EGL_TRUE) continue;
    found.push_back({static_cast<int>(index), device});
  }
  std::sort(found.begin(), found.end(),
            [](const CudaDevice& a, const CudaDevice& b) { return a.cuda_index < b.cuda_index; });
  return found;
}

}  // namespace

struct EglContext::Impl {
  std::string platform;
  EGLDisplay display = EGL_NO_DISPLAY;
  bool display_acquired = false;
  EGLContext context = EGL_NO_CONTEXT;
  int gl_major = 0, gl_minor = 0;

  ~Impl() {
    if (context != EGL_NO_CONTEXT) {
      if (eglGetCurrentContext() == context) {
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      }
      eglDestroyContext(display, context);
    }
    if (display_acquired) DisplayRegistry::get().release(display);
  }

  // initializes `display` and makes a current GLES 3 context on it
  void open(EGLDisplay d, std::string name) {
    platform = std::move(name);
    display = d;
    if (display == EGL_NO_DISPLAY) throw_egl("eglGetPlatformDisplayEXT", platform);
    const auto [egl_major, egl_minor] = DisplayRegistry::get().acquire(display, platform);
    display_acquired = true;
    const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
    if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) {
      throw Error("renderer: " + platform + " lacks EGL_KHR_surfaceless_context");
    }
    const bool egl15 = egl_major > 1 || (egl_major == 1 && egl_minor >= 5);
    const bool create_context = egl15 || has_extension(extensions, "EGL_KHR_create_context");

    // a GLES 3 config; we draw into framebuffer objects, so any surface type does
    EGLConfig config = nullptr;
    EGLint num_configs = 0;
    const EGLint renderable = create_context ? EGL_OPENGL_ES3_BIT : EGL_OPENGL_ES2_BIT;
    for (EGLint surface_type : {EGLint{EGL_PBUFFER_BIT}, EGLint{0}}) {
      const EGLint attribs[] = {EGL_RENDERABLE_TYPE, renderable, EGL_SURFACE_TYPE, surface_type,
                                EGL_NONE};
      if (eglChooseConfig(display, attribs, &config, 1, &num_configs) != EGL_TRUE) {
        throw_egl("eglChooseConfig", platform);
      }
      if (num_configs > 0) break;
    }
    if (num_configs == 0) {
      if (!has_extension(extensions, "EGL_KHR_no_config_context")) {
        throw Error("renderer: " + platform + " has no OpenGL ES 3 EGL config");
      }
      config = nullptr;  // EGL_NO_CONFIG_KHR
    }

    // GLES 3.2, else 3.1, else 3.0
    if (eglBindAPI(EGL_OPENGL_ES_API) != EGL_TRUE) throw_egl("eglBindAPI", platform);
    for (EGLint minor : {2, 1, 0}) {
      const EGLint versioned[] = {EGL_CONTEXT_MAJOR_VERSION_KHR, 3,
                                  EGL_CONTEXT_MINOR_VERSION_KHR, minor, EGL_NONE};
      const EGLint plain[] = {EGL_CONTEXT_CLIENT_VERSION, 3, EGL_NONE};
      context = eglCreateContext(display, config, EGL_NO_CONTEXT,
                                 create_context ? versioned : plain);
      if (context != EGL_NO_CONTEXT || !create_context) break;
    }
    if (context == EGL_NO_CONTEXT) throw_egl("eglCreateContext (OpenGL ES 3)", platform);
    if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context) != EGL_TRUE) {
      throw_egl("eglMakeCurrent", platform);
    }
    glGetIntegerv(GL_MAJOR_VERSION, &gl_major);
    glGetIntegerv(GL_MINOR_VERSION, &gl_minor);
    if (gl_major < 3) {
      throw Error("renderer: " + platform + " gave OpenGL ES " + std::to_string(gl_major) + "." +
                  std::to_string(gl_minor) + ", 3.0 at least is needed");
    }
  }
};

EglContext::EglContext(int cuda_device, bool force_surfaceless, const Log& log) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_EXT_platform_base")) {
    throw Error("renderer: EGL lacks EGL_EXT_platform_base (client extensions: " +
                std::string(client ? client : "none") + ")");
  }
  auto get_platform_display = load<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (!get_platform_display) throw Error("renderer: eglGetProcAddress(eglGetPlatformDisplayEXT)");

  // an NVIDIA device: the one asked for (an error if absent), else the first one
  if (!force_surfaceless) {
    int listed = 0;
    const std::vector<CudaDevice> devices = nvidia_devices(client, &listed);
    if (cuda_device >= 0) {
      auto it = std::find_if(devices.begin(), devices.end(), [&](const CudaDevice& d) {
        return d.cuda_index == cuda_device;
      });
      if (it == devices.end()) {
        std::ostringstream found;
        for (size_t i = 0; i < devices.size(); ++i) {
          found << (i ? ", " : "") << devices[i].cuda_index;
        }
        throw Error("renderer: no NVIDIA EGL device with CUDA index " +
                    std::to_string(cuda_device) + "; EGL lists " + std::to_string(listed) +
                    " device(s), " +
                    (devices.empty() ? std::string("none with EGL_NV_device_cuda")
                                     : "with CUDA indices " + found.str()));
      }
      impl_ = std::make_unique<Impl>();
      impl_->open(get_platform_display(EGL_PLATFORM_DEVICE_EXT, it->device, nullptr),
                  "nvidia-device " + std::to_string(it->cuda_index));
      return;
    }
    if (!devices.empty()) {
      auto candidate = std::make_unique<Impl>();
      try {
        candidate->open(get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[0].device, nullptr),
                        "nvidia-device " + std::to_string(devices[0].cuda_index));
        impl_ = std::move(candidate);
        return;
      } catch (const Error& e) {
        log.warning(std::string(e.what()) + "; falling back to mesa-surfaceless");
      }
    }
  } else if (cuda_device >= 0) {
    log.info("renderer: force_surfaceless set, CUDA device " + std::to_string(cuda_device) +
             " ignored");
  }

  // Mesa's surfaceless platform (llvmpipe without a GPU)
  if (!has_extension(client, "EGL_MESA_platform_surfaceless")) {
    throw Error("renderer: no NVIDIA EGL device and no EGL_MESA_platform_surfaceless (client "
                "extensions: " + std::string(client) + ")");
  }
  impl_ = std::make_unique<Impl>();
  impl_->open(get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr),
              "mesa-surfaceless");
}

EglContext::~EglContext() = default;

void EglContext::make_current() {
  if (eglGetCurrentContext() == impl_->context) return;
  if (eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context) != EGL_TRUE) {
    throw_egl("eglMakeCurrent", impl_->platform);
  }
}

const std::string& EglContext::platform() const { return impl_->platform; }
int EglContext::gl_major() const { return impl_->gl_major; }
int EglContext::gl_minor() const { return impl_->gl_minor; }

}  // namespace onav::sim
