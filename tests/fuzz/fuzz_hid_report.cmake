# Report decoders: generic HID (descriptor embedded in the input), Switch Pro, Xbox 360, GIP,
# plus the pad mapping and the handshake sessions fed with the same bytes.
posecast_add_fuzzer(fuzz_hid_report LIBS posecast::input)
