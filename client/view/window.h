// A GLFW window with an OpenGL 3.3 core context and orbit-camera mouse input. Only the window
// mode uses it; the headless mode never calls into GLFW.
#pragma once

#include <string>

#include "client/view/scene.h"

struct GLFWwindow;

namespace posecast::view {

class Window {
 public:
  Window() = default;
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;
  ~Window();

  bool Open(int width, int height, const std::string& title, std::string* error);
  bool should_close() const;
  // Swaps, polls events and applies mouse drags (orbit) and the wheel (zoom) to *camera.
  void EndFrame(OrbitCamera* camera);
  void framebuffer_size(int* width, int* height) const;

 private:
  GLFWwindow* window_ = nullptr;
  bool initialized_ = false;
  double last_x_ = 0.0, last_y_ = 0.0;
  bool dragging_ = false;
};

}  // namespace posecast::view
