#include "client/view/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "client/view/bitmap_font.h"
#include "client/view/gl.h"

namespace posecast::view {
namespace {

// Texel layout (RGBA32F texture buffers):
//   skin:  ((v * num_sets + s) * 2) joints as floats, then weights
//   morph: ((t * num_vertices + v) * 2) position delta, then normal delta
//   pose:  per item at its offset: 3 texels per joint (rows of the 3x4), then morph weights
//          packed 4 per texel.
constexpr const char* kSkinVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform samplerBuffer u_skin;
uniform samplerBuffer u_morph;
uniform samplerBuffer u_pose;
uniform int u_num_sets;
uniform int u_num_targets;
uniform int u_num_vertices;
uniform int u_num_joints;
uniform int u_pose_offset;
uniform mat4 u_model;
uniform mat3 u_model_normal;
uniform mat4 u_view_proj;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_world_normal;

void main() {
  vec3 p = a_position;
  vec3 n = a_normal;
  for (int t = 0; t < u_num_targets; ++t) {
    float w = texelFetch(u_pose, u_pose_offset + 3 * u_num_joints + t / 4)[t % 4];
    if (w != 0.0) {
      int base = (t * u_num_vertices + gl_VertexID) * 2;
      p += w * texelFetch(u_morph, base).xyz;
      n += w * texelFetch(u_morph, base + 1).xyz;
    }
  }
  vec3 sp = vec3(0.0);
  vec3 sn = vec3(0.0);
  if (u_num_sets == 0) {
    sp = p;
    sn = n;
  }
  vec4 hp = vec4(p, 1.0);
  for (int s = 0; s < u_num_sets; ++s) {
    int base = (gl_VertexID * u_num_sets + s) * 2;
    vec4 joints = texelFetch(u_skin, base);
    vec4 weights = texelFetch(u_skin, base + 1);
    for (int k = 0; k < 4; ++k) {
      float w = weights[k];
      if (w == 0.0) continue;
      int row = u_pose_offset + 3 * int(joints[k]);
      vec4 r0 = texelFetch(u_pose, row);
      vec4 r1 = texelFetch(u_pose, row + 1);
      vec4 r2 = texelFetch(u_pose, row + 2);
      sp += w * vec3(dot(r0, hp), dot(r1, hp), dot(r2, hp));
      // Normal matrix: inverse-transpose of the upper 3x3 = cofactor / determinant.
      vec3 c0 = vec3(r0.x, r1.x, r2.x);
      vec3 c1 = vec3(r0.y, r1.y, r2.y);
      vec3 c2 = vec3(r0.z, r1.z, r2.z);
      mat3 cofactor = mat3(cross(c1, c2), cross(c2, c0), cross(c0, c1));
      float det = dot(c0, cross(c1, c2));
      mat3 normal_matrix = abs(det) > 1e-30 ? cofactor * (1.0 / det) : cofactor;
      sn += w * (normal_matrix * n);
    }
  }
  v_position = sp;
  v_normal = sn;
  v_world_normal = u_model_normal * sn;
  gl_Position = u_view_proj * (u_model * vec4(sp, 1.0));
}
)";

constexpr const char* kSkinFragmentShader = R"(#version 330 core
in vec3 v_world_normal;
uniform vec3 u_color;
uniform vec3 u_light;
out vec4 o_color;
void main() {
  float len = length(v_world_normal);
  vec3 n = len > 0.0 ? v_world_normal / len : vec3(0.0);
  if (!gl_FrontFacing) n = -n;
  float diffuse = max(dot(n, u_light), 0.0);
  o_color = vec4(u_color * (0.3 + 0.7 * diffuse), 1.0);
}
)";

constexpr const char* kTextVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_pixel;
uniform vec2 u_viewport;
void main() {
  gl_Position = vec4(a_pixel.x / u_viewport.x * 2.0 - 1.0, 1.0 - a_pixel.y / u_viewport.y * 2.0, 0.0, 1.0);
}
)";

constexpr const char* kTextFragmentShader = R"(#version 330 core
uniform vec3 u_color;
out vec4 o_color;
void main() { o_color = vec4(u_color, 1.0); }
)";

bool Compile(unsigned type, const char* source, unsigned* shader, std::string* error) {
  *shader = glCreateShader(type);
  glShaderSource(*shader, 1, &source, nullptr);
  glCompileShader(*shader);
  GLint ok = 0;
  glGetShaderiv(*shader, GL_COMPILE_STATUS, &ok);
  if (ok) return true;
  char log[2048] = {};
  glGetShaderInfoLog(*shader, sizeof log, nullptr, log);
  *error = std::string(type == GL_VERTEX_SHADER ? "vertex" : "fragment") + " shader: " + log;
  glDeleteShader(*shader);
  *shader = 0;
  return false;
}

// Links vs (+ fs when given); capture_varyings lists transform feedback outputs.
bool Link(const char* vs, const char* fs, std::span<const char* const> capture_varyings,
          unsigned* program, std::string* error) {
  unsigned v = 0, f = 0;
  if (!Compile(GL_VERTEX_SHADER, vs, &v, error)) return false;
  if (fs != nullptr && !Compile(GL_FRAGMENT_SHADER, fs, &f, error)) {
    glDeleteShader(v);
    return false;
  }
  *program = glCreateProgram();
  glAttachShader(*program, v);
  if (f != 0) glAttachShader(*program, f);
  if (!capture_varyings.empty()) {
    glTransformFeedbackVaryings(*program, static_cast<GLsizei>(capture_varyings.size()),
                                capture_varyings.data(), GL_INTERLEAVED_ATTRIBS);
  }
  glLinkProgram(*program);
  glDeleteShader(v);
  if (f != 0) glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(*program, GL_LINK_STATUS, &ok);
  if (ok) return true;
  char log[2048] = {};
  glGetProgramInfoLog(*program, sizeof log, nullptr, log);
  *error = std::string("link: ") + log;
  glDeleteProgram(*program);
  *program = 0;
  return false;
}

void MakeTextureBuffer(const void* data, size_t bytes, unsigned* buffer, unsigned* texture) {
  static const float kDummy[4] = {0, 0, 0, 0};
  if (bytes == 0) {  // samplers must always have storage behind them
    data = kDummy;
    bytes = sizeof kDummy;
  }
  glGenBuffers(1, buffer);
  glBindBuffer(GL_TEXTURE_BUFFER, *buffer);
  glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(bytes), data, GL_STATIC_DRAW);
  glGenTextures(1, texture);
  glBindTexture(GL_TEXTURE_BUFFER, *texture);
  glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, *buffer);
  glBindBuffer(GL_TEXTURE_BUFFER, 0);
}

// Area-weighted vertex normals for meshes that come without.
std::vector<glm::vec3> ComputeNormals(const skinning::SkinMesh& m) {
  std::vector<glm::vec3> normals(m.positions.size(), glm::vec3(0.0f));
  for (size_t i = 0; i + 2 < m.indices.size(); i += 3) {
    const uint32_t a = m.indices[i], b = m.indices[i + 1], c = m.indices[i + 2];
    const glm::vec3 n = glm::cross(m.positions[b] - m.positions[a], m.positions[c] - m.positions[a]);
    normals[a] += n;
    normals[b] += n;
    normals[c] += n;
  }
  for (glm::vec3& n : normals) {
    const float len = glm::length(n);
    n = len > 0.0f ? n / len : glm::vec3(0.0f, 1.0f, 0.0f);
  }
  return normals;
}

}  // namespace

Renderer::~Renderer() {
  for (GpuMesh& m : meshes_) {
    glDeleteVertexArrays(1, &m.vao);
    const unsigned buffers[] = {m.positions, m.normals, m.indices, m.skin_buffer, m.morph_buffer};
    glDeleteBuffers(5, buffers);
    const unsigned textures[] = {m.skin_texture, m.morph_texture};
    glDeleteTextures(2, textures);
  }
  if (draw_.id) glDeleteProgram(draw_.id);
  if (capture_.id) glDeleteProgram(capture_.id);
  if (text_program_) glDeleteProgram(text_program_);
  if (pose_buffer_) glDeleteBuffers(1, &pose_buffer_);
  if (pose_texture_) glDeleteTextures(1, &pose_texture_);
  if (text_vbo_) glDeleteBuffers(1, &text_vbo_);
  if (text_vao_) glDeleteVertexArrays(1, &text_vao_);
  if (feedback_buffer_) glDeleteBuffers(1, &feedback_buffer_);
  if (capture_framebuffer_) glDeleteFramebuffers(1, &capture_framebuffer_);
  if (capture_color_) glDeleteRenderbuffers(1, &capture_color_);
}

bool Renderer::BuildSkinProgram(bool capture, Program* p, std::string* error) {
  static const char* const kVaryings[] = {"v_position", "v_normal"};
  if (!Link(kSkinVertexShader, capture ? nullptr : kSkinFragmentShader,
            capture ? std::span<const char* const>(kVaryings) : std::span<const char* const>(),
            &p->id, error)) {
    *error = std::string(capture ? "capture program: " : "draw program: ") + *error;
    return false;
  }
  glUseProgram(p->id);
  glUniform1i(glGetUniformLocation(p->id, "u_skin"), 0);
  glUniform1i(glGetUniformLocation(p->id, "u_morph"), 1);
  glUniform1i(glGetUniformLocation(p->id, "u_pose"), 2);
  p->num_sets = glGetUniformLocation(p->id, "u_num_sets");
  p->num_targets = glGetUniformLocation(p->id, "u_num_targets");
  p->num_vertices = glGetUniformLocation(p->id, "u_num_vertices");
  p->num_joints = glGetUniformLocation(p->id, "u_num_joints");
  p->pose_offset = glGetUniformLocation(p->id, "u_pose_offset");
  p->model = glGetUniformLocation(p->id, "u_model");
  p->model_normal = glGetUniformLocation(p->id, "u_model_normal");
  p->view_proj = glGetUniformLocation(p->id, "u_view_proj");
  p->color = glGetUniformLocation(p->id, "u_color");
  p->light = glGetUniformLocation(p->id, "u_light");
  glUseProgram(0);
  return true;
}

bool Renderer::Init(std::string* error) {
  if (!BuildSkinProgram(false, &draw_, error) || !BuildSkinProgram(true, &capture_, error)) {
    return false;
  }
  if (!Link(kTextVertexShader, kTextFragmentShader, {}, &text_program_, error)) {
    *error = "text program: " + *error;
    return false;
  }
  text_viewport_ = glGetUniformLocation(text_program_, "u_viewport");
  text_color_ = glGetUniformLocation(text_program_, "u_color");
  glGenVertexArrays(1, &text_vao_);
  glGenBuffers(1, &text_vbo_);
  glBindVertexArray(text_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, text_vbo_);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glBindVertexArray(0);
  glGenBuffers(1, &pose_buffer_);
  glGenTextures(1, &pose_texture_);
  glGenBuffers(1, &feedback_buffer_);
  // Transform feedback draws need a complete framebuffer even with rasterisation off (a
  // surfaceless context has none by default).
  glGenFramebuffers(1, &capture_framebuffer_);
  glGenRenderbuffers(1, &capture_color_);
  glBindRenderbuffer(GL_RENDERBUFFER, capture_color_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, 1, 1);
  GLint previous = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previous);
  glBindFramebuffer(GL_FRAMEBUFFER, capture_framebuffer_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, capture_color_);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
  const GLenum status = glGetError();
  if (status != GL_NO_ERROR) {
    *error = "OpenGL error " + std::to_string(status) + " while setting up the renderer";
    return false;
  }
  return true;
}

int Renderer::AddMesh(const skinning::MeshAsset& asset, std::string* error) {
  const skinning::SkinMesh& m = asset.mesh;
  while (glGetError() != GL_NO_ERROR) {
  }  // report only this upload's errors
  if (m.num_vertices() == 0 || m.indices.empty()) {
    *error = "mesh has no triangles";
    return -1;
  }
  GpuMesh g;
  g.num_vertices = m.num_vertices();
  g.num_indices = static_cast<int>(m.indices.size());
  g.num_sets = m.num_sets;
  g.num_targets = m.num_targets;
  g.palette_size = std::max(asset.num_joints, m.min_palette_size());
  const std::vector<glm::vec3> normals = m.normals.empty() ? ComputeNormals(m) : m.normals;

  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.positions);
  glBindBuffer(GL_ARRAY_BUFFER, g.positions);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.positions.size() * sizeof(glm::vec3)),
               m.positions.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  glGenBuffers(1, &g.normals);
  glBindBuffer(GL_ARRAY_BUFFER, g.normals);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(normals.size() * sizeof(glm::vec3)),
               normals.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  glGenBuffers(1, &g.indices);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.indices);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.indices.size() * sizeof(uint32_t)),
               m.indices.data(), GL_STATIC_DRAW);
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);

  std::vector<float> skin;
  skin.reserve(m.joints.size() * 8);
  for (size_t i = 0; i < m.joints.size(); ++i) {
    for (int k = 0; k < 4; ++k) skin.push_back(static_cast<float>(m.joints[i][k]));
    for (int k = 0; k < 4; ++k) skin.push_back(m.weights[i][k]);
  }
  MakeTextureBuffer(skin.data(), skin.size() * sizeof(float), &g.skin_buffer, &g.skin_texture);
  std::vector<float> morph;
  morph.reserve(m.target_positions.size() * 8);
  for (size_t i = 0; i < m.target_positions.size(); ++i) {
    const glm::vec3& dp = m.target_positions[i];
    const glm::vec3& dn = m.target_normals[i];
    morph.insert(morph.end(), {dp.x, dp.y, dp.z, 0.0f, dn.x, dn.y, dn.z, 0.0f});
  }
  MakeTextureBuffer(morph.data(), morph.size() * sizeof(float), &g.morph_buffer, &g.morph_texture);
  const GLenum status = glGetError();
  if (status != GL_NO_ERROR) {
    *error = "OpenGL error " + std::to_string(status) + " while uploading the mesh";
    return -1;
  }
  meshes_.push_back(g);
  return static_cast<int>(meshes_.size()) - 1;
}

int Renderer::mesh_palette_size(int mesh) const {
  return mesh >= 0 && mesh < num_meshes() ? meshes_[static_cast<size_t>(mesh)].palette_size : 0;
}

int Renderer::mesh_targets(int mesh) const {
  return mesh >= 0 && mesh < num_meshes() ? meshes_[static_cast<size_t>(mesh)].num_targets : 0;
}

std::string Renderer::Check(const DrawItem& item) const {
  if (item.mesh < 0 || item.mesh >= num_meshes()) return "no such mesh";
  const GpuMesh& g = meshes_[static_cast<size_t>(item.mesh)];
  if (static_cast<int>(item.palette.size()) < g.palette_size) {
    return "palette has " + std::to_string(item.palette.size()) + " joints, mesh needs " +
           std::to_string(g.palette_size);
  }
  if (!item.morph_weights.empty() && static_cast<int>(item.morph_weights.size()) != g.num_targets) {
    return "morph weights: " + std::to_string(item.morph_weights.size()) + " given, mesh has " +
           std::to_string(g.num_targets);
  }
  return {};
}

void Renderer::UploadPoses(std::span<const DrawItem> items) {
  size_t texels = 0;
  pose_offsets_.resize(items.size());  // grows only when more items are drawn than before
  for (size_t i = 0; i < items.size(); ++i) {
    pose_offsets_[i] = static_cast<int>(texels);
    if (!Check(items[i]).empty()) continue;
    const GpuMesh& g = meshes_[static_cast<size_t>(items[i].mesh)];
    texels += 3 * static_cast<size_t>(g.palette_size) + (static_cast<size_t>(g.num_targets) + 3) / 4;
  }
  texels = std::max<size_t>(texels, 1);
  if (pose_staging_.size() < texels * 4) pose_staging_.resize(texels * 4);
  std::fill(pose_staging_.begin(), pose_staging_.begin() + static_cast<long>(texels * 4), 0.0f);
  for (size_t i = 0; i < items.size(); ++i) {
    if (!Check(items[i]).empty()) continue;
    const GpuMesh& g = meshes_[static_cast<size_t>(items[i].mesh)];
    float* out = pose_staging_.data() + static_cast<size_t>(pose_offsets_[i]) * 4;
    for (int j = 0; j < g.palette_size; ++j) {
      const glm::mat4& m = items[i].palette[static_cast<size_t>(j)];
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) *out++ = m[c][r];
      }
    }
    for (size_t t = 0; t < items[i].morph_weights.size(); ++t) out[t] = items[i].morph_weights[t];
  }
  glBindBuffer(GL_TEXTURE_BUFFER, pose_buffer_);
  if (texels > pose_capacity_texels_) {
    pose_capacity_texels_ = std::max(texels, pose_capacity_texels_ * 2);
    glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(pose_capacity_texels_ * 16), nullptr,
                 GL_STREAM_DRAW);
    glBindTexture(GL_TEXTURE_BUFFER, pose_texture_);
    glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, pose_buffer_);
  }
  glBufferSubData(GL_TEXTURE_BUFFER, 0, static_cast<GLsizeiptr>(texels * 16), pose_staging_.data());
  glBindBuffer(GL_TEXTURE_BUFFER, 0);
}

void Renderer::BindMesh(const Program& p, const GpuMesh& g, const DrawItem& item, int offset) {
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_BUFFER, g.skin_texture);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_BUFFER, g.morph_texture);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_BUFFER, pose_texture_);
  glUniform1i(p.num_sets, g.num_sets);
  glUniform1i(p.num_targets, item.morph_weights.empty() ? 0 : g.num_targets);
  glUniform1i(p.num_vertices, g.num_vertices);
  glUniform1i(p.num_joints, g.palette_size);
  glUniform1i(p.pose_offset, offset);
  glUniformMatrix4fv(p.model, 1, GL_FALSE, &item.model[0][0]);
  const glm::mat3 model_normal = glm::transpose(glm::inverse(glm::mat3(item.model)));
  glUniformMatrix3fv(p.model_normal, 1, GL_FALSE, &model_normal[0][0]);
  glBindVertexArray(g.vao);
}

int Renderer::Draw(std::span<const DrawItem> items, const glm::mat4& view,
                   const glm::mat4& projection, int width, int height,
                   const glm::vec3& background) {
  glViewport(0, 0, width, height);
  glClearColor(background.r, background.g, background.b, 1.0f);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  UploadPoses(items);
  glUseProgram(draw_.id);
  const glm::mat4 view_proj = projection * view;
  glUniformMatrix4fv(draw_.view_proj, 1, GL_FALSE, &view_proj[0][0]);
  // Key light from above and behind the camera's right shoulder.
  const glm::mat4 camera_to_world = glm::inverse(view);
  const glm::vec3 light = glm::normalize(glm::vec3(camera_to_world * glm::vec4(0.4f, 0.7f, 0.6f, 0.0f)));
  glUniform3fv(draw_.light, 1, &light[0]);
  int skipped = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    if (!Check(items[i]).empty()) {
      ++skipped;
      continue;
    }
    const GpuMesh& g = meshes_[static_cast<size_t>(items[i].mesh)];
    BindMesh(draw_, g, items[i], pose_offsets_[i]);
    glUniform3fv(draw_.color, 1, &items[i].color[0]);
    glDrawElements(GL_TRIANGLES, g.num_indices, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
  glUseProgram(0);
  return skipped;
}

void Renderer::DrawText(std::string_view text, int x, int y, int scale, const glm::vec3& color,
                        int width, int height) {
  if (scale < 1) scale = 1;
  text_vertices_.clear();
  int pen = x;
  for (char c : text) {
    const Glyph& glyph = GlyphFor(c);
    for (int row = 0; row < kGlyphHeight; ++row) {
      for (int col = 0; col < kGlyphWidth; ++col) {
        if (!glyph.Lit(col, row)) continue;
        const float x0 = static_cast<float>(pen + col * scale), y0 = static_cast<float>(y + row * scale);
        const float x1 = x0 + static_cast<float>(scale), y1 = y0 + static_cast<float>(scale);
        text_vertices_.insert(text_vertices_.end(), {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1});
      }
    }
    pen += (kGlyphWidth + 1) * scale;
  }
  if (text_vertices_.empty()) return;
  glDisable(GL_DEPTH_TEST);
  glUseProgram(text_program_);
  glUniform2f(text_viewport_, static_cast<float>(width), static_cast<float>(height));
  glUniform3fv(text_color_, 1, &color[0]);
  glBindVertexArray(text_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, text_vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(text_vertices_.size() * sizeof(float)),
               text_vertices_.data(), GL_STREAM_DRAW);
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(text_vertices_.size() / 2));
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindVertexArray(0);
  glUseProgram(0);
}

bool Renderer::Capture(const DrawItem& item, std::span<glm::vec3> positions,
                       std::span<glm::vec3> normals, std::string* error) {
  if (const std::string problem = Check(item); !problem.empty()) {
    *error = problem;
    return false;
  }
  const GpuMesh& g = meshes_[static_cast<size_t>(item.mesh)];
  const size_t n = static_cast<size_t>(g.num_vertices);
  if (positions.size() != n || (!normals.empty() && normals.size() != n)) {
    *error = "capture: output spans must hold one entry per vertex";
    return false;
  }
  UploadPoses(std::span<const DrawItem>(&item, 1));
  GLint previous_framebuffer = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previous_framebuffer);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, capture_framebuffer_);
  const size_t bytes = n * 6 * sizeof(float);
  glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, feedback_buffer_);
  if (bytes > feedback_capacity_) {
    glBufferData(GL_TRANSFORM_FEEDBACK_BUFFER, static_cast<GLsizeiptr>(bytes), nullptr, GL_STREAM_READ);
    feedback_capacity_ = bytes;
  }
  glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, feedback_buffer_);
  glUseProgram(capture_.id);
  const glm::mat4 identity(1.0f);
  glUniformMatrix4fv(capture_.view_proj, 1, GL_FALSE, &identity[0][0]);
  BindMesh(capture_, g, item, 0);
  glEnable(GL_RASTERIZER_DISCARD);
  GLuint query = 0;
  glGenQueries(1, &query);
  glBeginQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN, query);
  glBeginTransformFeedback(GL_POINTS);
  glDrawArrays(GL_POINTS, 0, g.num_vertices);
  glEndTransformFeedback();
  glEndQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN);
  glDisable(GL_RASTERIZER_DISCARD);
  GLuint written = 0;
  glGetQueryObjectuiv(query, GL_QUERY_RESULT, &written);
  glDeleteQueries(1, &query);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(previous_framebuffer));
  glBindVertexArray(0);
  glUseProgram(0);
  bool ok = written == n;
  if (ok) {
    const float* data = static_cast<const float*>(
        glMapBufferRange(GL_TRANSFORM_FEEDBACK_BUFFER, 0, static_cast<GLsizeiptr>(bytes), GL_MAP_READ_BIT));
    if (data == nullptr) {
      ok = false;
    } else {
      for (size_t v = 0; v < n; ++v) {
        positions[v] = glm::vec3(data[v * 6], data[v * 6 + 1], data[v * 6 + 2]);
        if (!normals.empty()) normals[v] = glm::vec3(data[v * 6 + 3], data[v * 6 + 4], data[v * 6 + 5]);
      }
      glUnmapBuffer(GL_TRANSFORM_FEEDBACK_BUFFER);
    }
  }
  glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, 0);
  if (!ok) *error = "transform feedback wrote " + std::to_string(written) + " of " + std::to_string(n) + " vertices";
  return ok;
}

Offscreen::~Offscreen() {
  if (framebuffer_) glDeleteFramebuffers(1, &framebuffer_);
  if (color_) glDeleteRenderbuffers(1, &color_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
}

bool Offscreen::Create(int width, int height, std::string* error) {
  width_ = width;
  height_ = height;
  glGenFramebuffers(1, &framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glGenRenderbuffers(1, &color_);
  glBindRenderbuffer(GL_RENDERBUFFER, color_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_);
  glGenRenderbuffers(1, &depth_);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    *error = "offscreen framebuffer incomplete (status " + std::to_string(status) + ")";
    return false;
  }
  return true;
}

void Offscreen::Bind() const { glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_); }

void Offscreen::ReadRgb(std::vector<uint8_t>* rgb) const {
  const size_t row = static_cast<size_t>(width_) * 3;
  rgb->resize(row * static_cast<size_t>(height_));
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGB, GL_UNSIGNED_BYTE, rgb->data());
  // OpenGL rows are bottom-up; images are top-down.
  std::vector<uint8_t> swap(row);
  for (int y = 0; y < height_ / 2; ++y) {
    uint8_t* a = rgb->data() + row * static_cast<size_t>(y);
    uint8_t* b = rgb->data() + row * static_cast<size_t>(height_ - 1 - y);
    std::memcpy(swap.data(), a, row);
    std::memcpy(a, b, row);
    std::memcpy(b, swap.data(), row);
  }
}

}  // namespace posecast::view
