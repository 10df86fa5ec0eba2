# glTF importer tests (anim/import/) and the `posecast eval` CLI contract.
foreach(name import_assets import_interpolation import_errors eval_cli fast_path_assets)
  list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/${name}_test.cc)
endforeach()
list(APPEND POSECAST_ANIM_TEST_LIBS posecast::anim_import nlohmann_json::nlohmann_json)
