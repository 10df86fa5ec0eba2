# protocol/crypto.h figures: HMAC-SHA256 of a UDP cookie / address-token message (what posecastd
# computes per bind and per received frame ack) and SHA-256 of the default character (per asset
# load and per cached asset the client checks). Run by hand:
#   build/tests/bench/crypto_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
if(TARGET posecast_default_rig)
  add_executable(crypto_bench ${CMAKE_CURRENT_LIST_DIR}/crypto_bench.cc)
  posecast_defaults(crypto_bench)
  target_link_libraries(crypto_bench PRIVATE posecast_protocol posecast_default_rig
                        benchmark::benchmark)
endif()
