# Footfall on one Docker host: a master server, three operators, a headless
# viewer that renders the scene into the `viewer-out` volume, and a relay with a
# second viewer behind it (how many viewers watch without loading the master).
#
#   docker/build-images.sh          # build footfall:local (see docker/README.md)
#   docker-compose up -d            # or `docker compose up -d` with Compose v2
#   footfall probe --json           # from the host: the server is on 127.0.0.1:5570-5572
#   docker-compose down -v          # stop and remove everything
#
# CURVE (authenticated, encrypted traffic) with keys made by `footfall keys`:
#   docker-compose -f docker-compose.yml -f docker-compose.curve.yml up -d
#
# Elsewhere, with a registry reachable, `docker-compose build` builds the image
# from python:3.11-slim; here docker/build-images.sh builds a local base first.
#
# Variables: FOOTFALL_IMAGE (default footfall:local), BASE_IMAGE (for
# `docker-compose build`), FOOTFALL_PORT / FOOTFALL_SCENE_PORT /
# FOOTFALL_CONTROL_PORT (host ports on 127.0.0.1; they must be consecutive).

x-footfall: &footfall
  image: ${FOOTFALL_IMAGE:-footfall:local}
  init: true                      # a real PID 1: signals forwarded, zombies reaped
  stop_grace_period: 5s           # SIGTERM, then SIGKILL after 5 s
  networks: [footfall]
  # A name lookup made while a container is cut off the network waits for the
  # resolver's timeout, and ZeroMQ's reconnect waits with it (glibc's default,
  # 5 s x 2 attempts, held a client back 4 s after its network returned).
  # Docker's own DNS answers in milliseconds.
  dns_opt: ["timeout:1", "attempts:1"]
  logging:
    driver: json-file
    options: {max-size: "10m", max-file: "3"}

x-client: &client
  <<: *footfall
  # A client keeps its avatar while the server is down and reconnects by
  # itself, so it does not wait for the server's health; if it crashes it is
  # restarted (but a `docker stop` is respected).
  restart: unless-stopped
  depends_on: [server]
  healthcheck:
    # Healthy while the server sees this operator (FOOTFALL_USER) streaming.
    test: ['CMD-SHELL', 'footfall probe --server server:5570 --seconds 0 --json | python -c
      "import json, os, sys; users = [a[''user''] for a in json.load(sys.stdin)[''avatars'']];
      sys.exit(0 if os.environ[''FOOTFALL_USER''] in users else 1)"']
    interval: 10s
    timeout: 20s
    retries: 3
    start_period: 30s

services:
  server:
    <<: *footfall
    build:
      context: .
      args:
        BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim}
    command: ["server", "--bind", "0.0.0.0", "--port", "5570"]
    restart: unless-stopped
    ports:
      - "127.0.0.1:${FOOTFALL_PORT:-5570}:5570"
      - "127.0.0.1:${FOOTFALL_SCENE_PORT:-5571}:5571"
      - "127.0.0.1:${FOOTFALL_CONTROL_PORT:-5572}:5572"
    healthcheck:
      test: ["CMD", "footfall", "probe", "--server", "127.0.0.1:5570", "--seconds", "0",
             "--json"]
      interval: 5s
      timeout: 20s
      retries: 3
      start_period: 20s

  client-ada:
    <<: *client
    command: ["client", "--server", "server:5570", "--user", "ada",
              "--source", "figure8", "--colour", "0.10,0.70,0.75"]
    environment: {FOOTFALL_USER: ada}

  client-ben:
    <<: *client
    command: ["client", "--server", "server:5570", "--user", "ben",
              "--source", "synthetic:standing?y=2.5", "--colour", "0.25,0.35,0.95"]
    environment: {FOOTFALL_USER: ben}

  client-cleo:
    <<: *client
    command: ["client", "--server", "server:5570", "--user", "cleo",
              "--source", "synthetic:figure8-height?y=-2.5", "--colour", "0.85,0.30,0.75"]
    environment: {FOOTFALL_USER: cleo}

  viewer:
    <<: *footfall
    # Headless (EGL on Mesa llvmpipe): renders 10 s of the live scene at
    # 5 frames/s, 960x540, into the viewer-out volume, /out/scene.mp4 and its last frame
    # /out/scene.png, exits, and is started again (a fresh clip every ~10 s).
    command: ["viewer", "--server", "server:5570", "--headless", "--seconds", "10",
              "--fps", "5", "--width", "960", "--height", "540", "--samples", "0",
              "--wait", "60",
              "--video", "/out/scene.mp4", "--snapshot", "/out/scene.png"]
    restart: unless-stopped
    depends_on:
      server:
        condition: service_healthy
    volumes:
      - viewer-out:/out

  relay:
    <<: *footfall
    # Republishes the master's scene; viewers connect to relay:5580 as to a master.
    command: ["relay", "--server", "server:5570", "--bind", "0.0.0.0", "--port", "5580"]
    restart: unless-stopped
    depends_on: [server]

  viewer-relayed:
    <<: *footfall
    # Like `viewer`, through the relay: /out/relayed.mp4 and /out/relayed.png.
    command: ["viewer", "--server", "relay:5580", "--headless", "--seconds", "10",
              "--fps", "5", "--width", "960", "--height", "540", "--samples", "0",
              "--wait", "60",
              "--video", "/out/relayed.mp4", "--snapshot", "/out/relayed.png"]
    restart: unless-stopped
    depends_on:
      server:
        condition: service_healthy
      relay:
        condition: service_started
    volumes:
      - viewer-out:/out

networks:
  footfall: {}

volumes:
  viewer-out: {}
