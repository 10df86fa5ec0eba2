#include "client/view/window.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>

namespace posecast::view {
namespace {

std::string g_glfw_error;
double g_scroll = 0.0;

void OnGlfwError(int code, const char* description) {
  g_glfw_error = "GLFW error " + std::to_string(code) + ": " + (description ? description : "?");
}

void OnScroll(GLFWwindow*, double, double dy) { g_scroll += dy; }

}  // namespace

Window::~Window() {
  if (window_ != nullptr) glfwDestroyWindow(window_);
  if (initialized_) glfwTerminate();
}

bool Window::Open(int width, int height, const std::string& title, std::string* error) {
  glfwSetErrorCallback(OnGlfwError);
  if (!glfwInit()) {
    *error = "glfwInit failed: " + g_glfw_error;
    return false;
  }
  initialized_ = true;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (window_ == nullptr) {
    *error = "glfwCreateWindow(OpenGL 3.3 core) failed: " + g_glfw_error;
    return false;
  }
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(1);
  glfwSetScrollCallback(window_, OnScroll);
  return true;
}

bool Window::should_close() const { return window_ == nullptr || glfwWindowShouldClose(window_); }

void Window::framebuffer_size(int* width, int* height) const {
  glfwGetFramebufferSize(window_, width, height);
  *width = std::max(*width, 1);
  *height = std::max(*height, 1);
}

void Window::EndFrame(OrbitCamera* camera) {
  glfwSwapBuffers(window_);
  glfwPollEvents();
  double x = 0.0, y = 0.0;
  glfwGetCursorPos(window_, &x, &y);
  const bool down = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  if (down && dragging_) {
    camera->yaw -= static_cast<float>(x - last_x_) * 0.01f;
    camera->pitch = std::clamp(camera->pitch + static_cast<float>(y - last_y_) * 0.01f, -1.4f, 1.4f);
  }
  dragging_ = down;
  last_x_ = x;
  last_y_ = y;
  if (g_scroll != 0.0) {
    camera->zoom = std::clamp(camera->zoom * std::pow(0.9f, static_cast<float>(g_scroll)), 0.2f, 5.0f);
    g_scroll = 0.0;
  }
  if (glfwGetKey(window_, GLFW_KEY_ESCAPE) == GLFW_PRESS) glfwSetWindowShouldClose(window_, GLFW_TRUE);
}

}  // namespace posecast::view
