# posecast::input: HID controllers (hidapi hidraw backend, descriptors from sysfs) and non-HID pads
# over libusb (Xbox 360 wired, Xbox One GIP), report-descriptor parser, decoders, recordings,
# device sources with hot-plug, and the standard pad mapping. No sockets, no animation code.
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

file(GLOB POSECAST_INPUT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_input STATIC ${POSECAST_INPUT_SOURCES})
add_library(posecast::input ALIAS posecast_input)
posecast_defaults(posecast_input)
target_link_libraries(posecast_input
  PUBLIC Threads::Threads
  PRIVATE PkgConfig::HIDAPI PkgConfig::LIBUSB tomlplusplus::tomlplusplus)
# The shipped mapping file, so tools can find it next to the sources without installing.
target_compile_definitions(posecast_input PRIVATE
  POSECAST_INPUT_PADS_FILE="${CMAKE_CURRENT_SOURCE_DIR}/pads.toml")
# GCC 12 reports false -Wrestrict positives inside libstdc++ for `"literal" + std::string`
# (GCC bug 105329); the warning stays on for every other target.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(posecast_input PRIVATE -Wno-restrict)
endif()
