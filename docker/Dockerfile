# posecast on Debian 12, built the way README.md and CI build it: `.ci/install-deps`, then CMake.
# Not built on the development machines (no Docker engine there); it mirrors the tested path.
#   docker build -f docker/Dockerfile -t posecast .
FROM debian:12 AS build
WORKDIR /src
COPY . /src
RUN bash .ci/install-deps \
 && cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPOSECAST_BUILD_TESTS=OFF \
          -DPOSECAST_BUILD_BENCHMARKS=OFF \
 && cmake --build build -j2

FROM debian:12-slim AS runtime
# Runtime libraries only (posecastd and posecast-view link these dynamically).
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends libtomlplusplus3 libegl1 libegl-mesa0 \
      libgl1-mesa-dri libopengl0 libglfw3 zlib1g libhidapi-hidraw0 libusb-1.0-0 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/server/posecastd /src/build/server/posecast /usr/local/bin/
COPY --from=build /src/build/client/posecast-view /usr/local/bin/
EXPOSE 7430 9430
# Listen on every interface inside the container; the compose file publishes the port.
CMD ["posecastd", "--listen", "0.0.0.0:7430", "--metrics", "0.0.0.0:9430", "--state-dir", "/var/lib/posecast"]
