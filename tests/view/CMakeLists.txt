# Viewer and CPU skinning tests (client/skinning, client/view).
find_package(ZLIB REQUIRED)
# Mesa's llvmpipe allocates from JIT-compiled code that LeakSanitizer can neither unwind nor
# suppress by module, and never frees it before exit: leak checking is off for the tests that
# create GL contexts (ASan's memory-error checks and UBSan stay on).
set(gl_env "ASAN_OPTIONS=set:detect_leaks=0:abort_on_error=1")
posecast_add_test(view_skinning_test SOURCES view_skinning_test.cc
                  LIBS posecast::skinning posecast::mesh_asset posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json)
if(TARGET posecast)
  add_dependencies(view_skinning_test posecast)
endif()
posecast_add_test(view_render_test SOURCES view_render_test.cc
                  LIBS posecast::render posecast::skinning posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json ZLIB::ZLIB
                  ENV_MOD "${gl_env}")
if(TARGET posecast-view AND TARGET posecastd)
  posecast_add_test(view_program_test SOURCES view_program_test.cc
                    LIBS nlohmann_json::nlohmann_json ZLIB::ZLIB
                    ENV_MOD "${gl_env}")
  add_dependencies(view_program_test posecast-view posecastd)
endif()
