# posecast_render — GPU skinning renderer, headless EGL context, PNG writer, camera/layout.
# posecast-view — the thin render client (window through GLFW, or --headless).
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(ZLIB REQUIRED)

add_library(posecast_render STATIC renderer.cc headless_context.cc png_writer.cc scene.cc
            bitmap_font.cc)
add_library(posecast::render ALIAS posecast_render)
posecast_defaults(posecast_render)
target_link_libraries(posecast_render PUBLIC posecast::mesh_asset OpenGL::OpenGL OpenGL::EGL
                      PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json)

# The program needs the client library (client/lib, by the daemon work) and GLFW for windows.
find_package(glfw3 3.3 REQUIRED)
if(TARGET posecast_client)
  add_executable(posecast-view view_main.cc viewer.cc window.cc)
  posecast_defaults(posecast-view)
  target_link_libraries(posecast-view PRIVATE posecast::render posecast::client posecast::cli glfw)
  set_target_properties(posecast-view PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/client)
endif()
