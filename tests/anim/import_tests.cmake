# glTF importer tests (anim/import/) and the `posecast eval` CLI contract.
foreach(name import_assets import_interpolation import_errors fast_path_assets)
  posecast_add_test(anim_${name}_test SOURCES "${CMAKE_CURRENT_LIST_DIR}/${name}_test.cc"
                    LIBS posecast::anim_import posecast::anim nlohmann_json::nlohmann_json)
endforeach()
posecast_add_test(anim_eval_cli_test SOURCES "${CMAKE_CURRENT_LIST_DIR}/eval_cli_test.cc"
                  LIBS posecast::anim_import posecast::anim nlohmann_json::nlohmann_json)
# The CLI test runs the built tool.
add_dependencies(anim_eval_cli_test posecast)
