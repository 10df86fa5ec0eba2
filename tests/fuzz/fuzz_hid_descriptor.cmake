# HID report-descriptor parser: bytes as a descriptor, then every input report it declares is
# decoded from the input's own bytes (full length, truncated, and with a wrong report ID).
posecast_add_fuzzer(fuzz_hid_descriptor LIBS posecast::input)
