#include "server/sim/renderer.h"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <string_view>
#include <unordered_map>

#include "common/check.h"
#include "server/sim/egl_context.h"
#include "server/sim/gl_program.h"

namespace onav::sim {

namespace {

// vertex attribute locations (tests/bench/bare_draw.cpp uses the same)
constexpr GLuint kPositionLoc = 0, kColorLoc = 2, kIdLoc = 3, kCategoryLoc = 4, kUvLoc = 5;

// one vertex of the indexed scene: 20 bytes
struct Vertex {
  float position[3];   // world frame, metres
  uint8_t color[4];    // sRGB as seen (generated houses: lit, server/sim/shading.h); a: the
                       // instance's mpcat40 category (kCategories)
  uint32_t id;         // the instance's id
};
static_assert(sizeof(Vertex) == 20);

// one vertex of a render mesh (SceneData::render_meshes): 24 bytes
struct TexturedVertex {
  float position[3];   // world frame, metres
  float uv[2];         // glTF's: (0, 0) the image's top left
  uint8_t color[4];    // sRGB, without a texture; a unused
};
static_assert(sizeof(TexturedVertex) == 24);

// unlit, as habitat drew scans: the vertex's colour (a generated house's holds its lighting,
// baked: server/sim/shading.h)
constexpr const char* kVertexShader = R"(
precision highp float;
precision highp int;
layout(location = 0) in vec3 a_position;
layout(location = 2) in vec3 a_color;
layout(location = 3) in uint a_id;
layout(location = 4) in uint a_category;
uniform mat4 u_view;        // eye from world
uniform mat4 u_projection;  // clip from eye, y negated so that rows come out top first
uniform bool u_categories;  // the id target takes the category instead of the id
out vec3 v_rgb;
out float v_z;
flat out uint v_id;
void main() {
  vec4 eye = u_view * vec4(a_position, 1.0);
  v_rgb = a_color;
  v_z = -eye.z;
  v_id = u_categories ? a_category : a_id;
  gl_Position = u_projection * eye;
}
)";

constexpr const char* kFragmentShader = R"(
precision highp float;
precision highp int;
in vec3 v_rgb;
in float v_z;
flat in uint v_id;
layout(location = 0) out vec4 o_color;
#ifdef DEPTH_AS_BITS
layout(location = 1) out uint o_depth;
#else
layout(location = 1) out float o_depth;
#endif
layout(location = 2) out uint o_id;
uniform bool u_depth_normalised;  // the sensor's value, not metres
uniform vec3 u_depth_range;       // min, max, 1 / (max - min)
void main() {
  o_color = vec4(v_rgb, 1.0);
  float z = v_z;
  if (u_depth_normalised) z = (min(max(z, u_depth_range.x), u_depth_range.y) - u_depth_range.x) * u_depth_range.z;
#ifdef DEPTH_AS_BITS
  o_depth = floatBitsToUint(z);
#else
  o_depth = z;
#endif
  o_id = v_id;
}
)";

// A render mesh, unlit as habitat drew scans: the texture's colour (or the vertex's), and the
// planar depth as the scene program writes it. The id target is no draw buffer in this pass.
constexpr const char* kTexturedVertexShader = R"(
precision highp float;
layout(location = 0) in vec3 a_position;
layout(location = 2) in vec3 a_color;
layout(location = 5) in vec2 a_uv;
uniform mat4 u_view;
uniform mat4 u_projection;
out vec2 v_uv;
out vec3 v_rgb;
out float v_z;
void main() {
  vec4 eye = u_view * vec4(a_position, 1.0);
  v_uv = a_uv;
  v_rgb = a_color;
  v_z = -eye.z;
  gl_Position = u_projection * eye;
}
)";

constexpr const char* kTexturedFragmentShader = R"(
precision highp float;
precision highp int;
in vec2 v_uv;
in vec3 v_rgb;
in float v_z;
layout(location = 0) out vec4 o_color;
#ifdef DEPTH_AS_BITS
layout(location = 1) out uint o_depth;
#else
layout(location = 1) out float o_depth;
#endif
uniform bool u_textured;
uniform sampler2D u_texture;
uniform bool u_depth_normalised;
uniform vec3 u_depth_range;
void main() {
  o_color = vec4(u_textured ? texture(u_texture, v_uv).rgb : v_rgb, 1.0);
  float z = v_z;
  if (u_depth_normalised) z = (min(max(z, u_depth_range.x), u_depth_range.y) - u_depth_range.x) * u_depth_range.z;
#ifdef DEPTH_AS_BITS
  o_depth = floatBitsToUint(z);
#else
  o_depth = z;
#endif
}
)";

std::string hex(unsigned value) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X", value);
  return buf;
}

void check_gl(const char* what) { gl::check("renderer", what); }

void validate(const CameraSpec& c, GLint max_size) {
  if (c.width <= 0 || c.height <= 0 || c.width > max_size || c.height > max_size) {
    throw Error("renderer: camera size " + std::to_string(c.width) + "x" +
                std::to_string(c.height) + " outside 1.." + std::to_string(max_size));
  }
  if (!(c.hfov > 0 && c.hfov < std::numbers::pi_v<float>)) {
    throw Error("renderer: camera hfov " + std::to_string(c.hfov) + " rad outside (0, pi)");
  }
  if (!(c.near_plane > 0 && c.far_plane > c.near_plane && std::isfinite(c.far_plane))) {
    throw Error("renderer: camera clip planes near " + std::to_string(c.near_plane) + " far " +
                std::to_string(c.far_plane) + " (need 0 < near < far)");
  }
}

// the six frustum planes (a, b, c, d), inside where a x + b y + c z + d >= 0 (Gribb-Hartmann)
struct Frustum {
  Eigen::Vector4f planes[6];
  Eigen::Vector3f abs_normals[6];

  explicit Frustum(const Eigen::Matrix4f& clip_from_world) {
    const Eigen::Matrix4f& m = clip_from_world;
    for (int i = 0; i < 3; ++i) {
      planes[2 * i] = (m.row(3) + m.row(i)).transpose();
      planes[2 * i + 1] = (m.row(3) - m.row(i)).transpose();
    }
    for (int k = 0; k < 6; ++k) abs_normals[k] = planes[k].head<3>().cwiseAbs();
  }
  // whether the box (centre, half extents) lies wholly outside one plane
  bool outside(const Eigen::Vector3f& center, const Eigen::Vector3f& half) const {
    for (int k = 0; k < 6; ++k) {
      if (planes[k].head<3>().dot(center) + planes[k].w() + abs_normals[k].dot(half) < 0) {
        return true;
      }
    }
    return false;
  }
};

bool has_gl_extension(std::string_view name) {
  GLint count = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &count);
  for (GLint i = 0; i < count; ++i) {
    const auto* ext =
        reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (ext != nullptr && name == ext) return true;
  }
  return false;
}

// how one colour attachment is read back: the single-channel format when the implementation
// allows it, else the always-allowed four-channel one
struct ReadFormat {
  GLenum format = GL_RGBA;
  GLenum type = GL_UNSIGNED_BYTE;
  bool single_channel = false;
};

ReadFormat query_read_format(GLenum attachment, GLenum red, GLenum rgba, GLenum type) {
  glReadBuffer(attachment);
  GLint format = 0, impl_type = 0;
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_FORMAT, &format);
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_TYPE, &impl_type);
  if (static_cast<GLenum>(format) == red && static_cast<GLenum>(impl_type) == type) {
    return {red, type, true};
  }
  return {rgba, type, false};
}

// a new VAO bound, with a new VBO of `vertices` and IBO of `indices` (static) bound in it;
// the caller sets the attributes and unbinds the VAO
template <class V>
void bind_new_buffers(const std::vector<V>& vertices, const std::vector<uint32_t>& indices,
                      GLuint* vao, GLuint* vbo, GLuint* ibo) {
  glGenVertexArrays(1, vao);
  glGenBuffers(1, vbo);
  glGenBuffers(1, ibo);
  glBindVertexArray(*vao);
  glBindBuffer(GL_ARRAY_BUFFER, *vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(V)), vertices.data(),
               GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, *ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(uint32_t)),
               indices.data(), GL_STATIC_DRAW);
}

// the GL objects of one uploaded scene
struct SceneGpu {
  // what the scene looked like at upload: a different scene at a recycled address differs
  const Eigen::Vector3f* positions = nullptr;
  size_t triangles = 0;
  size_t instances = 0;

  GLuint vao = 0, vbo = 0, ibo = 0;
  size_t bytes = 0;         // of the VBO and IBO
  uint64_t last_used = 0;   // the renderer's use counter at the last render or upload
  // the instances with triangles, in IBO order
  struct Range {
    uint32_t first = 0;   // first index
    uint32_t count = 0;   // number of indices
    Eigen::Vector3f center, half;  // world bounds
  };
  std::vector<Range> ranges;

  // the render meshes (SceneData::render_meshes), when the scene has them: one draw per mesh
  GLuint textured_vao = 0, textured_vbo = 0, textured_ibo = 0;
  struct Part {
    uint32_t first = 0, count = 0;   // indices
    GLuint texture = 0;              // 0: vertex colours
    Eigen::Vector3f center, half;    // world bounds
  };
  std::vector<Part> parts;
  std::vector<GLuint> textures;

  bool matches(const Scene& scene) const {
    return positions == scene.all_positions().data() && triangles == scene.triangle_count() &&
           instances == scene.instances().size();
  }
  void release() {
    glDeleteVertexArrays(1, &vao);
    glDeleteBuffers(1, &vbo);
    glDeleteBuffers(1, &ibo);
    vao = vbo = ibo = 0;
    glDeleteVertexArrays(1, &textured_vao);
    glDeleteBuffers(1, &textured_vbo);
    glDeleteBuffers(1, &textured_ibo);
    textured_vao = textured_vbo = textured_ibo = 0;
    if (!textures.empty()) glDeleteTextures(static_cast<GLsizei>(textures.size()), textures.data());
    textures.clear();
  }
};

}  // namespace

struct Renderer::Impl {
  RendererOptions options;
  EglContext egl;
  std::string description;
  RenderStats stats;
  GLint max_size = 0;

  // depth goes to R32F where float targets are renderable (GLES 3.2, EXT_color_buffer_float),
  // else as the float's bits into R32UI
  bool depth_as_bits = false;

  GLuint program = 0;
  GLint u_view = -1, u_projection = -1, u_categories = -1, u_depth_normalised = -1, u_depth_range = -1;
  // the render meshes' program (colour and depth of scans)
  GLuint textured_program = 0;
  GLint ut_view = -1, ut_projection = -1, ut_textured = -1, ut_texture = -1, ut_depth_normalised = -1,
        ut_depth_range = -1;
  GLint max_texture_size = 0;

  // render()'s framebuffer: colour, depth output, ids and the z-buffer
  GLuint fbo = 0;
  GLuint rb_color = 0, rb_depth = 0, rb_ids = 0, rb_z = 0;
  int fbo_width = 0, fbo_height = 0;
  ReadFormat depth_read, ids_read;
  unsigned draw_mask = ~0u;  // outputs bound as draw buffers now

  // state shadowed to skip redundant calls
  GLuint current_program = 0;
  int cull = -1;  // -1 unknown, 0 off, 1 on
  int viewport_w = -1, viewport_h = -1;

  // readback staging, sized with the camera
  std::vector<uint8_t> rgba;
  std::vector<uint32_t> wide;  // four channels of 32 bits, for RGBA fallback reads

  std::unordered_map<const Scene*, SceneGpu> scenes;
  size_t scene_bytes = 0;  // of every uploaded scene
  uint64_t uses = 0;

  Impl(RendererOptions o, const Log& log)
      : options(o), egl(o.cuda_device, o.force_surfaceless, log) {
    const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    description = egl.platform() + ": " + (renderer ? renderer : "?") + ", " +
                  (version ? version : "?");
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    depth_as_bits = !((egl.gl_major() == 3 && egl.gl_minor() >= 2) || egl.gl_major() > 3 ||
                      has_gl_extension("GL_EXT_color_buffer_float"));

    // programs
    const std::string header = std::string("#version 300 es\n") +
                               (depth_as_bits ? "#define DEPTH_AS_BITS\n" : "");
    program = gl::link_program(header + kVertexShader, header + kFragmentShader, "renderer", "scene");
    u_view = glGetUniformLocation(program, "u_view");
    u_projection = glGetUniformLocation(program, "u_projection");
    u_categories = glGetUniformLocation(program, "u_categories");
    u_depth_normalised = glGetUniformLocation(program, "u_depth_normalised");
    u_depth_range = glGetUniformLocation(program, "u_depth_range");
    textured_program = gl::link_program(header + kTexturedVertexShader, header + kTexturedFragmentShader,
                                        "renderer", "render mesh");
    ut_view = glGetUniformLocation(textured_program, "u_view");
    ut_projection = glGetUniformLocation(textured_program, "u_projection");
    ut_textured = glGetUniformLocation(textured_program, "u_textured");
    ut_texture = glGetUniformLocation(textured_program, "u_texture");
    ut_depth_normalised = glGetUniformLocation(textured_program, "u_depth_normalised");
    ut_depth_range = glGetUniformLocation(textured_program, "u_depth_range");
    glUseProgram(textured_program);
    glUniform1i(ut_texture, 0);
    glUseProgram(0);
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture_size);

    // fixed state: z-test, and front faces clockwise in window space (y is negated)
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glFrontFace(GL_CW);
    glCullFace(GL_BACK);
    glDisable(GL_DITHER);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);

    // framebuffers (storage comes with the first camera size)
    glGenFramebuffers(1, &fbo);
    glGenRenderbuffers(1, &rb_color);
    glGenRenderbuffers(1, &rb_depth);
    glGenRenderbuffers(1, &rb_ids);
    glGenRenderbuffers(1, &rb_z);
    check_gl("creating the renderer's GL objects");

    log.info("renderer: " + description +
             (depth_as_bits ? " (depth as R32UI bits: no float render targets)" : ""));
  }

  ~Impl() {
    // without the context there is nothing to delete: destroying it frees its objects
    try {
      egl.make_current();
    } catch (const Error&) {
      return;
    }
    for (auto& [scene, gpu] : scenes) gpu.release();
    glDeleteProgram(program);
    glDeleteProgram(textured_program);
    glDeleteFramebuffers(1, &fbo);
    const GLuint rbs[] = {rb_color, rb_depth, rb_ids, rb_z};
    glDeleteRenderbuffers(4, rbs);
  }

  void storage(GLuint rb, GLenum format, int w, int h) {
    glBindRenderbuffer(GL_RENDERBUFFER, rb);
    glRenderbufferStorage(GL_RENDERBUFFER, format, w, h);
  }

  static void check_complete(const char* which) {
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw Error(std::string("renderer: the ") + which + " framebuffer is incomplete (status " +
                  hex(status) + ")");
    }
  }

  // binds render()'s framebuffer, (re)allocating its attachments when the size changed
  void bind_targets(int w, int h) {
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    if (w == fbo_width && h == fbo_height) return;
    storage(rb_color, GL_RGBA8, w, h);
    storage(rb_depth, depth_as_bits ? GL_R32UI : GL_R32F, w, h);
    storage(rb_ids, GL_R32UI, w, h);
    storage(rb_z, GL_DEPTH_COMPONENT32F, w, h);
    if (fbo_width == 0) {
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb_color);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, rb_depth);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2, GL_RENDERBUFFER, rb_ids);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb_z);
    }
    check_complete("scene");
    depth_read = depth_as_bits
                     ? query_read_format(GL_COLOR_ATTACHMENT1, GL_RED_INTEGER, GL_RGBA_INTEGER,
                                         GL_UNSIGNED_INT)
                     : query_read_format(GL_COLOR_ATTACHMENT1, GL_RED, GL_RGBA, GL_FLOAT);
    ids_read = query_read_format(GL_COLOR_ATTACHMENT2, GL_RED_INTEGER, GL_RGBA_INTEGER,
                                 GL_UNSIGNED_INT);
    check_gl("sizing the scene framebuffer");
    fbo_width = w;
    fbo_height = h;
    const size_t pixels = static_cast<size_t>(w) * static_cast<size_t>(h);
    rgba.resize(pixels * 4);
    if (!depth_read.single_channel || !ids_read.single_channel) wide.resize(pixels * 4);
  }

  void use(GLuint p) {
    if (current_program != p) glUseProgram(p);
    current_program = p;
  }
  void set_cull(bool on) {
    if (cull == static_cast<int>(on)) return;
    if (on) {
      glEnable(GL_CULL_FACE);
    } else {
      glDisable(GL_CULL_FACE);
    }
    cull = on;
  }
  void viewport(int w, int h) {
    if (w == viewport_w && h == viewport_h) return;
    glViewport(0, 0, w, h);
    viewport_w = w;
    viewport_h = h;
  }

  SceneGpu& gpu_of(const Scene& scene) {
    auto it = scenes.find(&scene);
    if (it != scenes.end()) {
      if (it->second.matches(scene)) {
        it->second.last_used = ++uses;
        return it->second;
      }
      // a new scene at a freed one's address
      release(it);
    }
    SceneGpu& gpu = upload(scene);
    gpu.last_used = ++uses;
    scene_bytes += gpu.bytes;
    evict(&scene);
    return gpu;
  }

  void release(std::unordered_map<const Scene*, SceneGpu>::iterator it) {
    scene_bytes -= it->second.bytes;
    it->second.release();
    scenes.erase(it);
  }

  // releases the scenes rendered least recently, other than `keep`, while over the bound
  void evict(const Scene* keep) {
    while (scene_bytes > options.max_scene_bytes) {
      auto oldest = scenes.end();
      for (auto it = scenes.begin(); it != scenes.end(); ++it) {
        if (it->first == keep) continue;
        if (oldest == scenes.end() || it->second.last_used < oldest->second.last_used) oldest = it;
      }
      if (oldest == scenes.end()) return;
      release(oldest);
    }
  }

  SceneGpu& upload(const Scene& scene) {
    SceneGpu gpu;
    gpu.positions = scene.all_positions().data();
    gpu.triangles = scene.triangle_count();
    gpu.instances = scene.instances().size();

    // vertices and indices of every instance, one after the other
    const SceneData& data = scene.data();
    size_t nvert = 0, nidx = 0;
    for (const Mesh& m : data.meshes) {
      nvert += m.positions.size();
      nidx += m.indices.size();
    }
    if (nvert > std::numeric_limits<uint32_t>::max()) {
      throw Error("renderer: scene " + scene.name() + " has " + std::to_string(nvert) +
                  " vertices, more than 32-bit indices reach");
    }
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    vertices.reserve(nvert);
    indices.reserve(nidx);
    for (size_t i = 0; i < data.meshes.size(); ++i) {
      const Mesh& m = data.meshes[i];
      const InstanceId id = data.instances[i].id;
      const int mpcat40 = scene.mpcat40_of(id);
      ONAV_CHECK(mpcat40 >= 0 && mpcat40 < 256);
      const auto category = static_cast<uint8_t>(mpcat40);
      const auto base = static_cast<uint32_t>(vertices.size());

      for (size_t v = 0; v < m.positions.size(); ++v) {
        Vertex out{};
        const Eigen::Vector3f& p = m.positions[v];
        std::copy(p.data(), p.data() + 3, out.position);
        for (int k = 0; k < 3; ++k) out.color[k] = m.colors.empty() ? kDefaultGrey : m.colors[v][k];
        out.color[3] = category;
        out.id = id;
        vertices.push_back(out);
      }
      if (m.indices.empty()) continue;
      SceneGpu::Range range;
      range.first = static_cast<uint32_t>(indices.size());
      range.count = static_cast<uint32_t>(m.indices.size());
      const Eigen::AlignedBox3f& box = data.instances[i].bounds;
      range.center = box.center();
      range.half = box.sizes() / 2;
      gpu.ranges.push_back(range);
      for (uint32_t idx : m.indices) indices.push_back(base + idx);
    }

    // one VBO, one IBO, one VAO
    bind_new_buffers(vertices, indices, &gpu.vao, &gpu.vbo, &gpu.ibo);
    const auto stride = static_cast<GLsizei>(sizeof(Vertex));
    glEnableVertexAttribArray(kPositionLoc);
    glVertexAttribPointer(kPositionLoc, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(Vertex, position)));
    glEnableVertexAttribArray(kColorLoc);
    glVertexAttribPointer(kColorLoc, 3, GL_UNSIGNED_BYTE, GL_TRUE, stride,
                          reinterpret_cast<const void*>(offsetof(Vertex, color)));
    glEnableVertexAttribArray(kIdLoc);
    glVertexAttribIPointer(kIdLoc, 1, GL_UNSIGNED_INT, stride,
                           reinterpret_cast<const void*>(offsetof(Vertex, id)));
    glEnableVertexAttribArray(kCategoryLoc);
    glVertexAttribIPointer(kCategoryLoc, 1, GL_UNSIGNED_BYTE, stride,
                           reinterpret_cast<const void*>(offsetof(Vertex, color) + 3));
    glBindVertexArray(0);
    check_gl(("uploading scene " + scene.name()).c_str());
    gpu.bytes = vertices.size() * sizeof(Vertex) + indices.size() * sizeof(uint32_t);
    if (!data.render_meshes.empty()) upload_render_meshes(scene, &gpu);
    return scenes.emplace(&scene, std::move(gpu)).first->second;
  }

  // the render meshes and their textures (mipmapped, trilinear, repeating as glTF's default)
  void upload_render_meshes(const Scene& scene, SceneGpu* gpu) {
    const SceneData& data = scene.data();
    for (size_t t = 0; t < data.textures.size(); ++t) {
      const Texture& tex = data.textures[t];
      if (tex.width > max_texture_size || tex.height > max_texture_size) {
        throw Error("renderer: scene " + scene.name() + ": texture " + std::to_string(t) + " is " +
                    std::to_string(tex.width) + "x" + std::to_string(tex.height) + ", larger than " +
                    std::to_string(max_texture_size) + " (GL_MAX_TEXTURE_SIZE)");
      }
    }
    gpu->textures.resize(data.textures.size());
    if (!gpu->textures.empty()) glGenTextures(static_cast<GLsizei>(gpu->textures.size()), gpu->textures.data());
    for (size_t t = 0; t < data.textures.size(); ++t) {
      const Texture& tex = data.textures[t];
      glBindTexture(GL_TEXTURE_2D, gpu->textures[t]);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, tex.width, tex.height, 0, GL_RGB, GL_UNSIGNED_BYTE, tex.rgb.data());
      glGenerateMipmap(GL_TEXTURE_2D);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
      gpu->bytes += tex.rgb.size() * 4 / 3;  // with its mipmaps
    }
    glBindTexture(GL_TEXTURE_2D, 0);

    std::vector<TexturedVertex> vertices;
    std::vector<uint32_t> indices;
    for (const TexturedMesh& m : data.render_meshes) {
      if (vertices.size() + m.positions.size() > std::numeric_limits<uint32_t>::max()) {
        throw Error("renderer: scene " + scene.name() + "'s render meshes have more vertices than 32-bit indices reach");
      }
      const auto base = static_cast<uint32_t>(vertices.size());
      Eigen::AlignedBox3f box;
      for (size_t v = 0; v < m.positions.size(); ++v) {
        TexturedVertex out{};
        std::copy(m.positions[v].data(), m.positions[v].data() + 3, out.position);
        box.extend(m.positions[v]);
        if (m.texture >= 0) {
          out.uv[0] = m.uvs[v].x();
          out.uv[1] = m.uvs[v].y();
        }
        for (int k = 0; k < 3; ++k) out.color[k] = m.colors.empty() ? kDefaultGrey : m.colors[v][k];
        vertices.push_back(out);
      }
      if (m.indices.empty()) continue;
      SceneGpu::Part part;
      part.first = static_cast<uint32_t>(indices.size());
      part.count = static_cast<uint32_t>(m.indices.size());
      part.texture = m.texture >= 0 ? gpu->textures[static_cast<size_t>(m.texture)] : 0;
      part.center = box.center();
      part.half = box.sizes() / 2;
      gpu->parts.push_back(part);
      for (uint32_t idx : m.indices) indices.push_back(base + idx);
    }
    bind_new_buffers(vertices, indices, &gpu->textured_vao, &gpu->textured_vbo, &gpu->textured_ibo);
    const auto stride = static_cast<GLsizei>(sizeof(TexturedVertex));
    glEnableVertexAttribArray(kPositionLoc);
    glVertexAttribPointer(kPositionLoc, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(TexturedVertex, position)));
    glEnableVertexAttribArray(kUvLoc);
    glVertexAttribPointer(kUvLoc, 2, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(TexturedVertex, uv)));
    glEnableVertexAttribArray(kColorLoc);
    glVertexAttribPointer(kColorLoc, 3, GL_UNSIGNED_BYTE, GL_TRUE, stride,
                          reinterpret_cast<const void*>(offsetof(TexturedVertex, color)));
    glBindVertexArray(0);
    check_gl(("uploading the render meshes of scene " + scene.name()).c_str());
    gpu->bytes += vertices.size() * sizeof(TexturedVertex) + indices.size() * sizeof(uint32_t);
  }

  // view and projection uniforms of the current program
  void set_camera(GLint view_loc, GLint projection_loc, const Eigen::Matrix4f& view, const Eigen::Matrix4f& proj) {
    glUniformMatrix4fv(view_loc, 1, GL_FALSE, view.data());
    glUniformMatrix4fv(projection_loc, 1, GL_FALSE, proj.data());
  }

  // binds the outputs asked for as draw buffers (the others are not written)
  void set_draw_buffers(unsigned outputs) {
    outputs &= kAllOutputs | kCategories;
    if (outputs == draw_mask) return;
    auto pick = [outputs](unsigned output, GLenum attachment) {
      return (outputs & output) ? attachment : GLenum{GL_NONE};
    };
    const GLenum buffers[3] = {pick(kRgb, GL_COLOR_ATTACHMENT0), pick(kDepth, GL_COLOR_ATTACHMENT1),
                               pick(kInstanceIds | kCategories, GL_COLOR_ATTACHMENT2)};
    glDrawBuffers(3, buffers);
    draw_mask = outputs;
  }

  // reads one single-channel 32-bit attachment into `out` (w x h), through `wide` when only
  // four-channel reads are allowed
  void read_32(GLenum attachment, const ReadFormat& fmt, int w, int h, void* out) {
    glReadBuffer(attachment);
    if (fmt.single_channel) {
      glReadPixels(0, 0, w, h, fmt.format, fmt.type, out);
      return;
    }
    glReadPixels(0, 0, w, h, fmt.format, fmt.type, wide.data());
    auto* dst = static_cast<uint8_t*>(out);
    const size_t pixels = static_cast<size_t>(w) * static_cast<size_t>(h);
    for (size_t i = 0; i < pixels; ++i) std::memcpy(dst + 4 * i, &wide[4 * i], 4);
  }

  void render(const Scene& scene, const Eigen::Isometry3f& world_from_camera,
              const CameraSpec& camera, unsigned outputs, Frame* out) {
    ONAV_CHECK(out != nullptr);
    validate(camera, max_size);
    if ((outputs & kInstanceIds) && (outputs & kCategories))
      throw Error("renderer: instance ids and categories share one target; ask for one of them");
    egl.make_current();
    SceneGpu& gpu = gpu_of(scene);
    const int w = camera.width, h = camera.height;
    const size_t pixels = static_cast<size_t>(w) * static_cast<size_t>(h);

    // camera
    const Eigen::Matrix4f view = world_from_camera.inverse().matrix();
    const Eigen::Matrix4f proj = gl::projection(camera);

    // targets and state; every target asked for cleared
    bind_targets(w, h);
    viewport(w, h);
    set_cull(scene.data().closed_geometry);
    const bool normalised = camera.depth_max > camera.depth_min;
    const float depth_range[3] = {camera.depth_min, camera.depth_max,
                                  normalised ? 1.0f / (camera.depth_max - camera.depth_min) : 0.0f};
    set_draw_buffers(outputs);
    const GLfloat clear_color[4] = {0, 0, 0, 0};
    const GLfloat clear_depth[4] = {0, 0, 0, 0};
    const GLuint clear_bits[4] = {0, 0, 0, 0};
    const GLuint clear_ids[4] = {kNoInstance, kNoInstance, kNoInstance, kNoInstance};
    const GLfloat far_z = 1.0f;
    if (outputs & kRgb) glClearBufferfv(GL_COLOR, 0, clear_color);
    if (outputs & kDepth) {
      if (depth_as_bits) {
        glClearBufferuiv(GL_COLOR, 1, clear_bits);
      } else {
        glClearBufferfv(GL_COLOR, 1, clear_depth);
      }
    }
    if (outputs & kInstanceIds) glClearBufferuiv(GL_COLOR, 2, clear_ids);
    if (outputs & kCategories) glClearBufferuiv(GL_COLOR, 2, clear_bits);  // void
    glClearBufferfv(GL_DEPTH, 0, &far_z);
    stats = {};
    const Frustum frustum(proj * view);

    // A scan with a render mesh: colour and depth from it (unlit, textured), then ids or
    // categories from the instance meshes over a z-buffer of their own, so that each pixel's id
    // is the semantic mesh's there, as habitat's semantic sensor drew it
    const unsigned seen = outputs & (kRgb | kDepth);
    const unsigned labels = outputs & (kInstanceIds | kCategories);
    const bool scan = !gpu.parts.empty();
    if (scan && seen) {
      set_draw_buffers(seen);
      use(textured_program);
      glUniformMatrix4fv(ut_view, 1, GL_FALSE, view.data());
      glUniformMatrix4fv(ut_projection, 1, GL_FALSE, proj.data());
      glUniform1i(ut_depth_normalised, normalised ? 1 : 0);
      glUniform3fv(ut_depth_range, 1, depth_range);
      glActiveTexture(GL_TEXTURE0);
      glBindVertexArray(gpu.textured_vao);
      for (const SceneGpu::Part& part : gpu.parts) {
        if (options.frustum_culling && frustum.outside(part.center, part.half)) continue;
        glBindTexture(GL_TEXTURE_2D, part.texture);
        glUniform1i(ut_textured, part.texture != 0 ? 1 : 0);
        glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(part.count), GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(static_cast<uintptr_t>(part.first) * 4));
        stats.triangles_drawn += part.count / 3;
      }
      glBindTexture(GL_TEXTURE_2D, 0);
      glBindVertexArray(0);
      if (labels) {
        set_draw_buffers(labels);
        glClearBufferfv(GL_DEPTH, 0, &far_z);
      }
    }
    if (!scan || labels) {
      use(program);
      set_camera(u_view, u_projection, view, proj);
      glUniform1i(u_categories, (outputs & kCategories) ? 1 : 0);
      glUniform1i(u_depth_normalised, normalised ? 1 : 0);
      glUniform3fv(u_depth_range, 1, depth_range);

      // visible instances, adjacent ones merged into one draw
      glBindVertexArray(gpu.vao);
      uint32_t run_first = 0, run_count = 0;
      auto flush = [&] {
        if (run_count == 0) return;
        glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(run_count), GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(static_cast<uintptr_t>(run_first) * 4));
        run_count = 0;
      };
      for (const SceneGpu::Range& r : gpu.ranges) {
        if (options.frustum_culling && frustum.outside(r.center, r.half)) {
          ++stats.instances_culled;
          continue;
        }
        ++stats.instances_drawn;
        stats.triangles_drawn += r.count / 3;
        if (run_count > 0 && run_first + run_count == r.first) {
          run_count += r.count;
        } else {
          flush();
          run_first = r.first;
          run_count = r.count;
        }
      }
      flush();
      glBindVertexArray(0);
    }

    // read back what was asked for; the first read waits for the frame
    out->width = w;
    out->height = h;
    if (outputs & kRgb) {
      glReadBuffer(GL_COLOR_ATTACHMENT0);
      glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
      out->rgb.resize(pixels * 3);
      uint8_t* dst = out->rgb.data();
      const uint8_t* src = rgba.data();
      for (size_t i = 0; i < pixels; ++i, dst += 3, src += 4) {
        dst[0] = src[0];
        dst[1] = src[1];
        dst[2] = src[2];
      }
    } else {
      out->rgb.clear();
    }
    if (outputs & kDepth) {
      out->depth.resize(pixels);
      read_32(GL_COLOR_ATTACHMENT1, depth_read, w, h, out->depth.data());
    } else {
      out->depth.clear();
    }
    if (outputs & kInstanceIds) {
      out->ids.resize(pixels);
      read_32(GL_COLOR_ATTACHMENT2, ids_read, w, h, out->ids.data());
    } else {
      out->ids.clear();
    }
    if (outputs & kCategories) {
      out->categories.resize(pixels);
      read_32(GL_COLOR_ATTACHMENT2, ids_read, w, h, out->categories.data());
    } else {
      out->categories.clear();
    }
    check_gl("rendering a frame");
  }

};

Renderer::Renderer(RendererOptions options, const Log& log)
    : impl_(std::make_unique<Impl>(options, log)) {}

Renderer::~Renderer() = default;

const std::string& Renderer::description() const { return impl_->description; }

void Renderer::upload(const Scene& scene) {
  impl_->egl.make_current();
  impl_->gpu_of(scene);
}

void Renderer::forget(const Scene& scene) {
  auto it = impl_->scenes.find(&scene);
  if (it == impl_->scenes.end()) return;
  impl_->egl.make_current();
  impl_->release(it);
}

size_t Renderer::uploaded_scenes() const { return impl_->scenes.size(); }
size_t Renderer::uploaded_bytes() const { return impl_->scene_bytes; }

void Renderer::render(const Scene& scene, const Eigen::Isometry3f& world_from_camera,
                      const CameraSpec& camera, unsigned outputs, Frame* out) {
  impl_->render(scene, world_from_camera, camera, outputs, out);
}

const RenderStats& Renderer::last_stats() const { return impl_->stats; }

}  // namespace onav::sim
