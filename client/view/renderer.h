// The GPU skinning renderer: meshes uploaded once, per frame one pose buffer (palettes as 3x4
// rows and morph weights, a texture buffer so rigs with hundreds of joints fit), drawn with a
// vertex shader that blends every JOINTS_n/WEIGHTS_n set and morph target and moves normals
// through the inverse-transpose of each palette matrix's upper 3x3. Needs a current OpenGL 3.3
// core context (headless EGL or a GLFW window).
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "client/skinning/mesh_asset.h"

namespace posecast::view {

struct DrawItem {
  int mesh = -1;
  glm::mat4 model{1.0f};                 // mesh-local to world (the frame's model matrix)
  std::span<const glm::mat4> palette;    // mesh-local joint matrices, >= the mesh's joint count
  std::span<const float> morph_weights;  // empty (zeros) or the mesh's target count
  glm::vec3 color{0.85f, 0.62f, 0.42f};
};

class Renderer {
 public:
  Renderer() = default;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  // Compiles the programs. False with the compiler/linker log.
  bool Init(std::string* error);
  // Uploads a mesh; returns its id (>= 0), or -1 with a message.
  int AddMesh(const skinning::MeshAsset& asset, std::string* error);
  int num_meshes() const { return static_cast<int>(meshes_.size()); }
  // Palette length the mesh's joint indices need, and its morph target count.
  int mesh_palette_size(int mesh) const;
  int mesh_targets(int mesh) const;

  // Empty when the item can be drawn with this renderer's meshes, else why not.
  std::string Check(const DrawItem& item) const;

  // Clears the bound framebuffer (viewport width x height) to `background` and draws every item
  // that passes Check (the others are skipped and counted in the return value).
  int Draw(std::span<const DrawItem> items, const glm::mat4& view, const glm::mat4& projection,
           int width, int height, const glm::vec3& background);

  // Text in pixel coordinates (x, y = top-left corner, origin top-left), glyph scale >= 1.
  void DrawText(std::string_view text, int x, int y, int scale, const glm::vec3& color, int width,
                int height);

  // Runs the skinning vertex shader for one item with transform feedback and reads back the
  // skinned mesh-local positions and normals (the same shader code that draws).
  bool Capture(const DrawItem& item, std::span<glm::vec3> positions, std::span<glm::vec3> normals,
               std::string* error);

 private:
  struct GpuMesh {
    unsigned vao = 0, positions = 0, normals = 0, indices = 0;
    unsigned skin_buffer = 0, skin_texture = 0, morph_buffer = 0, morph_texture = 0;
    int num_vertices = 0, num_indices = 0, num_sets = 0, num_targets = 0, palette_size = 0;
  };
  struct Program {
    unsigned id = 0;
    int num_sets = -1, num_targets = -1, num_vertices = -1, num_joints = -1, pose_offset = -1;
    int model = -1, model_normal = -1, view_proj = -1, color = -1, light = -1;
  };
  bool BuildSkinProgram(bool capture, Program* program, std::string* error);
  // Writes item poses into the pose buffer; returns each item's texel offset.
  void UploadPoses(std::span<const DrawItem> items);
  void BindMesh(const Program& program, const GpuMesh& mesh, const DrawItem& item, int offset);

  std::vector<GpuMesh> meshes_;
  Program draw_;
  Program capture_;
  unsigned pose_buffer_ = 0, pose_texture_ = 0;
  size_t pose_capacity_texels_ = 0;
  std::vector<float> pose_staging_;
  std::vector<int> pose_offsets_;
  unsigned text_program_ = 0, text_vao_ = 0, text_vbo_ = 0;
  int text_viewport_ = -1, text_color_ = -1;
  std::vector<float> text_vertices_;
  unsigned feedback_buffer_ = 0, capture_framebuffer_ = 0, capture_color_ = 0;
  size_t feedback_capacity_ = 0;
};

// An RGBA8 + depth offscreen framebuffer.
class Offscreen {
 public:
  Offscreen() = default;
  Offscreen(const Offscreen&) = delete;
  Offscreen& operator=(const Offscreen&) = delete;
  ~Offscreen();
  bool Create(int width, int height, std::string* error);
  void Bind() const;
  // Reads RGB rows top to bottom into *rgb (width * height * 3 bytes).
  void ReadRgb(std::vector<uint8_t>* rgb) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  unsigned framebuffer_ = 0, color_ = 0, depth_ = 0;
  int width_ = 0, height_ = 0;
};

}  // namespace posecast::view
