# Palette codec figures: bytes per joint per tick per encoding and asset (simulated 60 Hz stream,
# ack after 3 ticks), and encode / decode ns per joint. Run by hand:
#   build/tests/bench/protocol_codec_bench --benchmark_repetitions=5
if(TARGET posecast_anim_import AND TARGET posecast_default_rig)
  add_executable(protocol_codec_bench ${CMAKE_CURRENT_LIST_DIR}/protocol_codec_bench.cc)
  posecast_defaults(protocol_codec_bench)
  target_compile_definitions(protocol_codec_bench PRIVATE
    POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}")
  target_link_libraries(protocol_codec_bench PRIVATE posecast_protocol posecast_rig_asset
                        posecast::anim benchmark::benchmark)
endif()
