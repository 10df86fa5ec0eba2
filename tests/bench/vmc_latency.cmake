# VMC-in to wire latency: datagram received by the VMC receiver thread -> the frame with its
# effect taken from a subscriber's outbox, and -> the VMC-out datagrams carrying it sent.
add_executable(vmc_latency_bench ${CMAKE_CURRENT_LIST_DIR}/vmc_latency_bench.cc)
posecast_defaults(vmc_latency_bench)
target_link_libraries(vmc_latency_bench PRIVATE posecast_daemon posecast_vmc PkgConfig::LIBLO)
