# The deployment of compose.yaml with DDS Security (SECURITY.md): every participant
# authenticated by the CA, every topic granted, every RTPS message encrypted. An
# override file: it gives each service an identity and the certificates.
#
#   bash deploy/security/make-test-ca.sh /var/tmp/tessera-ca         # a TEST CA, outside any repository
#   install -d -m 0700 /srv/tessera-pki && cp /var/tmp/tessera-ca/{identity_ca,permissions_ca}.pem \
#     /var/tmp/tessera-ca/{governance,permissions}.p7s \
#     /var/tmp/tessera-ca/{sensor,sensor2,fusion,gateway}.{cert,key}.pem /srv/tessera-pki/
#   chown -R 10001 /srv/tessera-pki        # the images' user (uid 10001) reads the keys (0600)
#   TESSERA_PKI_DIR=/srv/tessera-pki podman-compose -f deploy/containers/compose.yaml \
#     -f deploy/containers/compose.secure.yaml up -d
#
# TESSERA_PKI_DIR is mounted read-only at /etc/tessera/pki in every container; never
# put the CA's private key (ca.key.pem) in it. This layout gives every container
# every identity's key, as the test CA's directory is laid out; a real deployment
# gives each host only its own (SECURITY.md) and uses its organisation's CA.
# Identities: fusion, gateway, the four lasers `sensor`, the depth camera `sensor2`
# (compose.yaml's sensor ids begin with those names, as a sensor identity's grant
# requires).
#
# The identity arguments go into each service's entrypoint, so that compose.yaml's
# commands apply unchanged (podman-compose 1.0 appends an override's `command` to
# the base's instead of replacing it; neither file sets an entrypoint otherwise).
x-pki: &pki "${TESSERA_PKI_DIR:?set TESSERA_PKI_DIR to the DDS Security directory}:/etc/tessera/pki:ro"

services:
  fusion:
    entrypoint: ["/usr/local/bin/tessera", "fusion", "--security-dir", "/etc/tessera/pki", "--security-name", "fusion"]
    volumes: [*pki]

  gateway:
    entrypoint: ["/usr/local/bin/tessera", "gateway", "--security-dir", "/etc/tessera/pki", "--security-name", "gateway"]
    volumes: ["map:/var/lib/tessera", *pki]

  laser-front-left:
    entrypoint: &laser ["/usr/local/bin/tessera", "laser", "--security-dir", "/etc/tessera/pki", "--security-name", "sensor"]
    volumes: [*pki]

  laser-rear-left:
    entrypoint: *laser
    volumes: [*pki]

  laser-rear-right:
    entrypoint: *laser
    volumes: [*pki]

  laser-front-right:
    entrypoint: *laser
    volumes: [*pki]

  depth-kinect:
    entrypoint: ["/usr/local/bin/tessera", "depth", "--security-dir", "/etc/tessera/pki", "--security-name", "sensor2"]
    volumes: ["${TESSERA_DATA_DIR:-../../../shared/data}:/data:ro", *pki]
