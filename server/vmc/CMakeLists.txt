# posecast_vmc: the VMC protocol (OSC over UDP) in and out. The humanoid mapping, T-pose
# normalisation, retargeting and OSC coding (liblo) are plain logic tested without sockets;
# vmc_link.cc is the socket and thread side.
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET GLOBAL liblo)
add_library(posecast_vmc STATIC
  humanoid.cc humanoid_rig.cc osc_codec.cc performer.cc marionette.cc source_filter.cc
  vmc_link.cc)
add_library(posecast::vmc ALIAS posecast_vmc)
posecast_defaults(posecast_vmc)
target_link_libraries(posecast_vmc PUBLIC posecast::anim posecast_graph Threads::Threads
                      PRIVATE PkgConfig::LIBLO)
