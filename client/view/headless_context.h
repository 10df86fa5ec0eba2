// An OpenGL 3.3 core context without any display: EGL on Mesa's surfaceless platform
// (llvmpipe). Never touches X11 or GLFW. Rendering goes into an offscreen framebuffer.
#pragma once

#include <string>

namespace posecast::view {

class HeadlessContext {
 public:
  HeadlessContext() = default;
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;
  ~HeadlessContext();

  // Creates the context and makes it current on this thread. False with a message naming the
  // failing EGL call and its error code.
  bool Create(std::string* error);
  std::string renderer() const;  // GL_RENDERER / GL_VERSION

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
};

}  // namespace posecast::view
