# Viewer and CPU skinning tests (client/skinning, client/view): two executables, because
# Mesa's llvmpipe allocates from JIT-compiled code that LeakSanitizer can neither unwind nor
# suppress by module, and never frees it before exit. Leak checking is off for the tests that
# create GL contexts (view_gl_test; ASan's memory-error checks and UBSan stay on) and on for the
# rest (view_test). The daemons those tests start check their own leaks (tests/support/process.h).
find_package(ZLIB REQUIRED)
set(gl_env "ASAN_OPTIONS=set:detect_leaks=0:abort_on_error=1")
posecast_add_test(view_test SOURCES view_skinning_test.cc
                  LIBS posecast::skinning posecast::mesh_asset posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json)
if(TARGET posecast)
  add_dependencies(view_test posecast)
endif()
set(view_gl_sources view_render_test.cc)
if(TARGET posecast-view AND TARGET posecastd)
  list(APPEND view_gl_sources view_program_test.cc)
endif()
posecast_add_test(view_gl_test SOURCES ${view_gl_sources}
                  LIBS posecast::render posecast::skinning posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json ZLIB::ZLIB
                  ENV_MOD "${gl_env}")
if(TARGET posecast-view AND TARGET posecastd)
  add_dependencies(view_gl_test posecast-view posecastd)
endif()
