# posecastd and a headless viewer writing frames to ./frames. Not run on the development
# machines (no Docker engine there): `docker compose -f docker/docker-compose.yml up --build`.
services:
  posecastd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["posecastd", "--listen", "0.0.0.0:7430", "--metrics", "0.0.0.0:9430",
              "--state-dir", "/var/lib/posecast"]
    ports:
      - "127.0.0.1:7430:7430"
      - "127.0.0.1:9430:9430"
    volumes:
      - posecast-state:/var/lib/posecast
  viewer:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on: [posecastd]
    command: ["posecast-view", "--connect", "posecastd:7430", "--headless", "--frames", "60",
              "--out", "/frames"]
    volumes:
      - ./frames:/frames
volumes:
  posecast-state:
