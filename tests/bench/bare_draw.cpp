#include "tests/bench/bare_draw.h"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>

#include "common/check.h"
#include "server/sim/egl_context.h"
#include "server/sim/gl_program.h"

namespace onav::bench {

namespace {

// the attribute locations of the Renderer's scene program
constexpr GLuint kPositionLoc = 0, kColorLoc = 2;

// one vertex of the triangle soup: 16 bytes
struct BareVertex {
  float position[3];  // world frame, metres
  uint8_t color[4];   // sRGB albedo, a unused
};
static_assert(sizeof(BareVertex) == 16);

// unlit, as the Renderer draws (a generated house's colours hold its lighting); renderer_test's
// BareBaselineAgreesWithRender holds the two together
constexpr const char* kVertexShader = R"(
layout(location = 0) in vec3 a_position;
layout(location = 2) in vec3 a_color;
uniform mat4 u_view;
uniform mat4 u_projection;
out vec3 v_color;
void main() {
  v_color = a_color;
  gl_Position = u_projection * (u_view * vec4(a_position, 1.0));
}
)";

constexpr const char* kFragmentShader = R"(
precision highp float;
in vec3 v_color;
layout(location = 0) out vec4 o_color;
void main() {
  o_color = vec4(v_color, 1.0);
}
)";

void check_gl(const char* what) { sim::gl::check("bare draw", what); }

}  // namespace

struct BareDraw::Impl {
  sim::EglContext egl;
  GLuint program = 0;
  GLint u_view = -1, u_projection = -1;
  GLuint fbo = 0, rb_color = 0, rb_z = 0;
  int width = 0, height = 0;

  // the soup of the scene drawn last
  const sim::Scene* scene = nullptr;
  const Eigen::Vector3f* positions = nullptr;  // what that scene looked like at upload
  GLuint vao = 0, vbo = 0;
  GLsizei vertices = 0;

  Impl(const sim::RendererOptions& o, const Log& log) : egl(o.cuda_device, o.force_surfaceless, log) {
    const std::string header = "#version 300 es\n";
    program = sim::gl::link_program(header + kVertexShader, header + kFragmentShader, "bare draw", "bare");
    u_view = glGetUniformLocation(program, "u_view");
    u_projection = glGetUniformLocation(program, "u_projection");
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DITHER);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glGenFramebuffers(1, &fbo);
    glGenRenderbuffers(1, &rb_color);
    glGenRenderbuffers(1, &rb_z);
    check_gl("creating the GL objects");
  }

  ~Impl() {
    try {
      egl.make_current();
    } catch (const Error&) {
      return;
    }
    release_soup();
    glDeleteProgram(program);
    glDeleteFramebuffers(1, &fbo);
    const GLuint rbs[] = {rb_color, rb_z};
    glDeleteRenderbuffers(2, rbs);
  }

  void release_soup() {
    glDeleteVertexArrays(1, &vao);
    glDeleteBuffers(1, &vbo);
    vao = vbo = 0;
    vertices = 0;
    scene = nullptr;
    positions = nullptr;
  }

  // three vertices per triangle, positions and colours
  void upload(const sim::Scene& s) {
    release_soup();
    std::vector<BareVertex> soup;
    soup.reserve(s.triangle_count() * 3);
    for (const sim::Mesh& m : s.data().meshes) {
      for (uint32_t idx : m.indices) {
        BareVertex v{};
        std::copy(m.positions[idx].data(), m.positions[idx].data() + 3, v.position);
        for (int k = 0; k < 3; ++k) v.color[k] = m.colors.empty() ? sim::kDefaultGrey : m.colors[idx][k];
        v.color[3] = 255;
        soup.push_back(v);
      }
    }
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(soup.size() * sizeof(BareVertex)),
                 soup.data(), GL_STATIC_DRAW);
    const auto stride = static_cast<GLsizei>(sizeof(BareVertex));
    glEnableVertexAttribArray(kPositionLoc);
    glVertexAttribPointer(kPositionLoc, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(BareVertex, position)));
    glEnableVertexAttribArray(kColorLoc);
    glVertexAttribPointer(kColorLoc, 3, GL_UNSIGNED_BYTE, GL_TRUE, stride,
                          reinterpret_cast<const void*>(offsetof(BareVertex, color)));
    glBindVertexArray(0);
    check_gl(("uploading the soup of scene " + s.name()).c_str());
    vertices = static_cast<GLsizei>(soup.size());
    scene = &s;
    positions = s.all_positions().data();
  }

  void bind_targets(int w, int h) {
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    if (w == width && h == height) return;
    glBindRenderbuffer(GL_RENDERBUFFER, rb_color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glBindRenderbuffer(GL_RENDERBUFFER, rb_z);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    if (width == 0) {
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb_color);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb_z);
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw Error("bare draw: the framebuffer is incomplete");
    }
    check_gl("sizing the framebuffer");
    width = w;
    height = h;
  }

  void render(const sim::Scene& s, const Eigen::Isometry3f& world_from_camera,
              const sim::CameraSpec& camera, std::vector<uint8_t>* out) {
    ONAV_CHECK(out != nullptr);
    ONAV_CHECK(camera.width > 0 && camera.height > 0);
    egl.make_current();
    if (scene != &s || positions != s.all_positions().data()) upload(s);
    const int w = camera.width, h = camera.height;

    // one draw of every triangle, double-sided, into one target
    bind_targets(w, h);
    glViewport(0, 0, w, h);
    glUseProgram(program);
    const Eigen::Matrix4f view = world_from_camera.inverse().matrix();
    const Eigen::Matrix4f proj = sim::gl::projection(camera);
    glUniformMatrix4fv(u_view, 1, GL_FALSE, view.data());
    glUniformMatrix4fv(u_projection, 1, GL_FALSE, proj.data());
    const GLfloat clear_color[4] = {0, 0, 0, 0};
    const GLfloat far_z = 1.0f;
    glClearBufferfv(GL_COLOR, 0, clear_color);
    glClearBufferfv(GL_DEPTH, 0, &far_z);
    glBindVertexArray(vao);
    glDrawArrays(GL_TRIANGLES, 0, vertices);
    glBindVertexArray(0);

    out->resize(static_cast<size_t>(w) * static_cast<size_t>(h) * 4);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, out->data());
    check_gl("rendering a frame");
  }
};

BareDraw::BareDraw(sim::RendererOptions options, const Log& log)
    : impl_(std::make_unique<Impl>(options, log)) {}

BareDraw::~BareDraw() = default;

void BareDraw::render(const sim::Scene& scene, const Eigen::Isometry3f& world_from_camera,
                      const sim::CameraSpec& camera, std::vector<uint8_t>* rgba) {
  impl_->render(scene, world_from_camera, camera, rgba);
}

}  // namespace onav::bench
