# Tests of the generated default character (anim/default_rig), through the real importer and
# runtime jobs. The export test also runs the `posecast` tool and the Khronos validator (node).
if(TARGET posecast_default_rig AND TARGET posecast_anim_import)
  foreach(part math mesh clips export)
    posecast_add_test(default_rig_${part}_test
      SOURCES ${CMAKE_CURRENT_LIST_DIR}/default_rig_${part}_test.cc
      LIBS posecast_default_rig posecast_anim_import posecast::anim posecast::protocol
           nlohmann_json::nlohmann_json)
  endforeach()
  if(TARGET posecast)
    add_dependencies(default_rig_export_test posecast)
  endif()
endif()
