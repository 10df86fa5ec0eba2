# posecastd config files (TOML) and state files (JSON): ParseConfig, ParseState, durations and
# addresses on arbitrary bytes. Corpus in corpus/fuzz_daemon_config/.
posecast_add_fuzzer(fuzz_daemon_config LIBS posecast_daemon)
