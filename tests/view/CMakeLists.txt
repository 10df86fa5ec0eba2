# Viewer and CPU skinning tests (client/skinning, client/view).
find_package(ZLIB REQUIRED)
posecast_add_test(view_skinning_test SOURCES view_skinning_test.cc
                  LIBS posecast::skinning posecast::mesh_asset posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json)
if(TARGET posecast)
  add_dependencies(view_skinning_test posecast)
endif()
posecast_add_test(view_render_test SOURCES view_render_test.cc
                  LIBS posecast::render posecast::skinning posecast::anim posecast::default_rig
                       nlohmann_json::nlohmann_json ZLIB::ZLIB)
if(TARGET posecast-view AND TARGET posecastd)
  posecast_add_test(view_program_test SOURCES view_program_test.cc
                    LIBS nlohmann_json::nlohmann_json ZLIB::ZLIB)
  add_dependencies(view_program_test posecast-view posecastd)
endif()
