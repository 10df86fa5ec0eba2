# posecast::cli (client/cli) — the command-line conventions of posecastd, posecast and posecast-view on
# CLI11 (Debian's libcli11-dev, header-only): help, usage errors and exit statuses, value parsers.
find_package(CLI11 REQUIRED)
add_library(posecast_cli STATIC command_line.cc values.cc)
add_library(posecast::cli ALIAS posecast_cli)
posecast_defaults(posecast_cli)
target_link_libraries(posecast_cli PUBLIC CLI11::CLI11)
