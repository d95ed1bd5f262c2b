# Tessera, a full deployment in containers: four simulated SICK LMS-291 on the
# corners of one car (the GPU paper's car park), a depth camera replaying the TUM
# RGB-D fr1/rpy sequence, fusion, and the gateway. One component per container,
# all on one network, talking Fast DDS over UDP (multicast discovery).
#
#   bash deploy/containers/build-images.sh --binary build/app/tessera   # or without --binary
#   podman-compose -f deploy/containers/compose.yaml up -d              # or: docker compose -f ... up -d
#   xdg-open "http://127.0.0.1:8080/?token=$TESSERA_GATEWAY_TOKEN"       # the viewer
#   podman-compose -f deploy/containers/compose.yaml down
#
# Variables: TESSERA_GATEWAY_TOKEN (required: the gateway's bearer token, e.g.
# `export TESSERA_GATEWAY_TOKEN=$(openssl rand -hex 16)`), TESSERA_DOMAIN (DDS
# domain, default 0), TESSERA_HTTP_PORT (host port
# of the viewer, default 8080, on 127.0.0.1), TESSERA_DATA_DIR (the shared data,
# default ../../../shared/data beside the repository), TESSERA_EPOCH_NS (the car's
# clock origin; the path is periodic, so any fixed value shared by the four lasers
# keeps them on one car).
#
# The gateway keeps its map in the named volume "map" (tessera_map): a `down` and
# an `up` start from it. compose.secure.yaml adds DDS Security to every service;
# the sensor ids begin with the name of the identity it gives each sensor
# (sensor-*, sensor2-*), as a sensor identity's grant requires.
#
# Transports: the built-in UDP transport with 4 MiB buffers. Containers have
# their own IPC namespaces, so shared memory between them matches nothing: do not
# give them deploy/profiles/lan.xml unless they share `ipc: host`. The profiles are
# in every image under /etc/tessera/profiles/ (add `--profile ...` to a command).
# docs/deploy.md has the other deployment styles.
name: tessera

x-tessera: &tessera
  networks: [tessera]
  restart: "no"
  # Fast DDS and the sensors need more than the defaults of a daemonless runtime.
  ulimits:
    nofile: {soft: 20000, hard: 20000}
    nproc: {soft: 32768, hard: 32768}

services:
  fusion:
    <<: *tessera
    image: localhost/tessera-fusion:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}"]

  gateway:
    <<: *tessera
    image: localhost/tessera-gateway:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--bind", "0.0.0.0", "--port", "8080",
              "--map-file", "/var/lib/tessera/world.twmf"]
    ports: ["127.0.0.1:${TESSERA_HTTP_PORT:-8080}:8080"]
    # The world map survives `down` and `up` (and a new image): saved every 2 s and
    # at exit to the named volume, loaded at start (docs/persistence.md). The image
    # makes /var/lib/tessera the unprivileged user's, and a new volume takes that
    # ownership. `down -v` (or `podman volume rm tessera_map`) starts a new map.
    volumes: ["map:/var/lib/tessera"]
    # Listening beyond the container's loopback needs a bearer token (>= 16
    # characters): the gateway refuses to start without one. Clients send
    # "Authorization: Bearer TOKEN"; the viewer is opened as /?token=TOKEN.
    # (A bare name passes the value through from the environment of `up`.)
    environment: [TESSERA_GATEWAY_TOKEN]

  laser-front-left:
    <<: *tessera
    image: localhost/tessera-laser:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--source", "sim", "--corner", "0", "--sensor-id", "sensor-front-left",
              "--epoch-ns", "${TESSERA_EPOCH_NS:-1700000000000000000}", "--rate-hz", "10"]

  laser-rear-left:
    <<: *tessera
    image: localhost/tessera-laser:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--source", "sim", "--corner", "1", "--sensor-id", "sensor-rear-left",
              "--epoch-ns", "${TESSERA_EPOCH_NS:-1700000000000000000}", "--rate-hz", "10"]

  laser-rear-right:
    <<: *tessera
    image: localhost/tessera-laser:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--source", "sim", "--corner", "2", "--sensor-id", "sensor-rear-right",
              "--epoch-ns", "${TESSERA_EPOCH_NS:-1700000000000000000}", "--rate-hz", "10"]

  laser-front-right:
    <<: *tessera
    image: localhost/tessera-laser:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--source", "sim", "--corner", "3", "--sensor-id", "sensor-front-right",
              "--epoch-ns", "${TESSERA_EPOCH_NS:-1700000000000000000}", "--rate-hz", "10"]

  depth-kinect:
    <<: *tessera
    image: localhost/tessera-depth:latest
    command: ["--domain", "${TESSERA_DOMAIN:-0}", "--source", "tum", "--path", "/data/tum-rgbd-fr1-rpy",
              "--sensor-id", "sensor2-kinect", "--replay", "recorded", "--loop"]
    volumes: ["${TESSERA_DATA_DIR:-../../../shared/data}:/data:ro"]

networks:
  tessera: {}

volumes:
  map: {}
