# Puts the deployment of compose.yaml on a network made beforehand, e.g. an
# internal one (no route out, no published ports), as the container test does:
#
#   podman network create --internal tessera-internal
#   TESSERA_NETWORK=tessera-internal podman-compose -f compose.yaml -f compose.internal.yaml up -d
#
# The gateway is then reached from inside the network (or the gateway
# container's network namespace, as tests/deploy/container_test.sh does).
networks:
  tessera:
    external: true
    name: ${TESSERA_NETWORK:-tessera-internal}
