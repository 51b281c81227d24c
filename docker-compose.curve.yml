# CURVE on: authenticated and encrypted traffic between every container.
#
#   docker-compose -f docker-compose.yml -f docker-compose.curve.yml up -d
#
# A one-shot `keys` service runs `footfall keys /keys --client ada ...` into the
# `keys` volume (existing keys are kept, so the server's identity survives
# restarts): the server's pair, one pair per operator, each allow-listed in
# authorized/ and speaking for that user only, and the `viewer` pair in
# authorized-viewers/ for the viewer and the healthchecks (operator motion is
# personal data: an unlisted viewer gets nothing). To probe from the host:
#   mkdir -p footfall-keys
#   for f in server.key viewer.key viewer.key_secret; do
#     docker cp "$(docker-compose ps -q server)":/keys/$f footfall-keys/; done
#   footfall probe --curve footfall-keys --json
# Operators on other machines get server.key and a pair of their own
# (`footfall keys DIR --client NAME`, its NAME.key copied into authorized/).

x-curve-client: &curve-client
  volumes: ["keys:/keys:ro"]
  healthcheck:
    test: ['CMD-SHELL', 'footfall probe --server server:5570 --curve /keys --seconds 0 --json
      | python -c "import json, os, sys; users = [a[''user''] for a in
      json.load(sys.stdin)[''avatars'']]; sys.exit(0 if os.environ[''FOOTFALL_USER''] in users
      else 1)"']

services:
  keys:
    image: ${FOOTFALL_IMAGE:-footfall:local}
    command: ["keys", "/keys", "--client", "ada", "--client", "ben", "--client", "cleo"]
    network_mode: none
    restart: "no"
    volumes: ["keys:/keys"]

  server:
    command: ["server", "--bind", "0.0.0.0", "--port", "5570", "--curve", "/keys"]
    volumes: ["keys:/keys:ro"]
    depends_on:
      keys:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "footfall", "probe", "--server", "127.0.0.1:5570", "--curve", "/keys",
             "--seconds", "0", "--json"]

  client-ada:
    <<: *curve-client
    command: ["client", "--server", "server:5570", "--curve", "/keys", "--user", "ada",
              "--source", "figure8", "--colour", "0.10,0.70,0.75"]

  client-ben:
    <<: *curve-client
    command: ["client", "--server", "server:5570", "--curve", "/keys", "--user", "ben",
              "--source", "synthetic:standing?y=2.5", "--colour", "0.25,0.35,0.95"]

  client-cleo:
    <<: *curve-client
    command: ["client", "--server", "server:5570", "--curve", "/keys", "--user", "cleo",
              "--source", "synthetic:figure8-height?y=-2.5", "--colour", "0.85,0.30,0.75"]

  viewer:
    command: ["viewer", "--server", "server:5570", "--curve-dir", "/keys", "--headless",
              "--seconds", "10", "--fps", "5", "--width", "960", "--height", "540",
              "--samples", "0", "--wait", "60",
              "--video", "/out/scene.mp4", "--snapshot", "/out/scene.png"]
    volumes: ["keys:/keys:ro", "viewer-out:/out"]

  relay:
    command: ["relay", "--server", "server:5570", "--bind", "0.0.0.0", "--port", "5580",
              "--curve", "/keys"]
    volumes: ["keys:/keys:ro"]

  viewer-relayed:
    command: ["viewer", "--server", "relay:5580", "--curve-dir", "/keys", "--headless",
              "--seconds", "10", "--fps", "5", "--width", "960", "--height", "540",
              "--samples", "0", "--wait", "60",
              "--video", "/out/relayed.mp4", "--snapshot", "/out/relayed.png"]
    volumes: ["keys:/keys:ro", "viewer-out:/out"]

volumes:
  keys: {}
