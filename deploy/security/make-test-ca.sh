#!/usr/bin/env bash
# Makes a TEST public-key infrastructure for DDS Security (docs/deploy.md, SECURITY.md):
# a CA (ECDSA P-256, as Fast DDS's own examples use), one identity per Tessera role,
# and the governance and permissions documents signed with S/MIME by that CA.
#
#   bash deploy/security/make-test-ca.sh DIR [--days N]
#   bash deploy/security/make-test-ca.sh DIR --revoke NAME   # later: revoke one identity
#
# DIR must not be inside a git working tree (private keys never belong in a repo).
# It receives the layout every `tessera ... --security-dir DIR --security-name NAME`
# reads (dds/DdsContext.h, SecurityOptions):
#   identity_ca.pem      CA certificate that signs identities (PKI-DH)
#   permissions_ca.pem   CA certificate that signs governance and permissions (here: the same CA)
#   governance.p7s       signed deploy/security/governance.xml
#   permissions.p7s      signed permissions (one grant per identity below)
#   NAME.cert.pem / NAME.key.pem   one identity each:
#     sensor, sensor2   may publish tessera/sensor_model and tessera/source_status (and
#               read ROS 2 scans, transforms, odometry and camera topics) under
#               their own sensor ids only: NAME and NAME-* (sensor-front, sensor2-b, ...),
#               i.e. in the DDS partitions tessera.sensor.NAME and tessera.sensor.NAME-*
#               (dds/SensorIdentity.h; fusion refuses a sample whose sensor_id is not
#               its writer's partition's)
#     fusion    reads tessera/sensor_model and tessera/source_status (every
#               tessera.sensor.* partition), writes
#               the grid, status and ROS 2 map topics
#     gateway   reads the grid, status and map topics
#     observer  a valid identity that may only read status: its sensor_model writer is refused
#   ca.key.pem           the CA's private key (keep it offline in a real deployment)
#   identity_crl.pem     only after --revoke: the CA's revocation list, which every
#                        process given DIR then applies to its peers (and itself)
#   intruder/            the same layout under a DIFFERENT CA, with identity "intruder"
#                        granted everything by its own CA: what a stranger can make
# Each host needs only the two CA certificates, the two .p7s files and its own
# NAME.cert.pem/NAME.key.pem. For production, use your organisation's CA and keep
# the keys in a secrets store; the rotation procedure is in SECURITY.md.
set -euo pipefail

usage() { echo "usage: $0 DIR [--days N] | $0 DIR --revoke NAME" >&2; exit 64; }
[ $# -ge 1 ] || usage
OUT=$1; shift
DAYS=3650 REVOKE=
while [ $# -gt 0 ]; do
  case $1 in
    --days) DAYS=$2; shift 2 ;;
    --revoke) REVOKE=$2; shift 2 ;;
    *) usage ;;
  esac
done
command -v openssl >/dev/null || { echo "$0: needs openssl (apt-get install openssl)" >&2; exit 69; }
HERE=$(cd "$(dirname "$0")" && pwd)

mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
if git -C "$OUT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "$0: $OUT is inside a git working tree; give a directory outside any repository" >&2
  exit 65
fi
umask 077

# --revoke NAME: add NAME's certificate to the CA's revocation list (an existing DIR).
if [ -n "$REVOKE" ]; then
  [ -f "$OUT/ca.key.pem" ] && [ -f "$OUT/$REVOKE.cert.pem" ] ||
    { echo "$0: $OUT has no CA key or no $REVOKE.cert.pem" >&2; exit 66; }
  printf '[ca]\ndefault_ca = tessera\n[tessera]\ndatabase = %s\ncrlnumber = %s\ncertificate = %s\nprivate_key = %s\ndefault_md = sha256\ndefault_crl_days = %s\n' \
    "$OUT/ca-index.txt" "$OUT/ca-crlnumber" "$OUT/ca.cert.pem" "$OUT/ca.key.pem" "$DAYS" >"$OUT/ca.cnf"
  [ -f "$OUT/ca-index.txt" ] || : >"$OUT/ca-index.txt"
  [ -f "$OUT/ca-crlnumber" ] || echo 01 >"$OUT/ca-crlnumber"
  openssl ca -batch -config "$OUT/ca.cnf" -revoke "$OUT/$REVOKE.cert.pem" 2>/dev/null
  openssl ca -batch -config "$OUT/ca.cnf" -gencrl -out "$OUT/identity_crl.pem" 2>/dev/null
  chmod 0644 "$OUT/identity_crl.pem"
  echo "make-test-ca: revoked $REVOKE; $OUT/identity_crl.pem goes to every host"
  exit 0
fi

# UTC validity window of the permissions grants: from yesterday (clock skew
# between hosts) to the end of the certificates' validity.
NOT_BEFORE=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
NOT_AFTER=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)

# make_ca DIR CN: a self-signed ECDSA P-256 CA in DIR/ca.key.pem, DIR/ca.cert.pem.
make_ca() {
  local dir=$1 cn=$2
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/ca.key.pem"
  openssl req -new -x509 -sha256 -days "$DAYS" -key "$dir/ca.key.pem" -out "$dir/ca.cert.pem" \
    -subj "/C=XX/O=Tessera test/CN=$cn" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,digitalSignature,keyCertSign,cRLSign"
  cp "$dir/ca.cert.pem" "$dir/identity_ca.pem"
  cp "$dir/ca.cert.pem" "$dir/permissions_ca.pem"
}

# make_identity DIR NAME: DIR/NAME.key.pem and DIR/NAME.cert.pem signed by DIR's CA.
make_identity() {
  local dir=$1 name=$2
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/$name.key.pem"
  openssl req -new -sha256 -key "$dir/$name.key.pem" -out "$dir/$name.csr" -subj "/C=XX/O=Tessera test/CN=$name"
  openssl x509 -req -sha256 -days "$DAYS" -in "$dir/$name.csr" -CA "$dir/ca.cert.pem" -CAkey "$dir/ca.key.pem" \
    -CAcreateserial -out "$dir/$name.cert.pem" \
    -extfile <(printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n') \
    2>/dev/null
  rm -f "$dir/$name.csr"
}

# The subject as Fast DDS compares it with a grant's subject_name (RFC 2253).
subject_of() { openssl x509 -in "$1" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'; }

topics() { local t; for t in "$@"; do printf '          <topic>%s</topic>\n' "$t"; done; }
partitions() { local p; for p in "$@"; do printf '          <partition>%s</partition>\n' "$p"; done; }

# criteria publish|subscribe "TOPICS" "PARTITIONS": one <publish> or <subscribe>.
# Without partitions only the default partition is allowed.
criteria() {
  local kind=$1 tops=$2 parts=$3
  local -; set -f  # partitions are patterns (tessera.sensor.*): split them, never glob them
  # shellcheck disable=SC2086
  printf '        <%s>\n          <topics>\n%s\n          </topics>\n' "$kind" "$(topics $tops)"
  if [ -n "$parts" ]; then
    # shellcheck disable=SC2086
    printf '          <partitions>\n%s\n          </partitions>\n' "$(partitions $parts)"
  fi
  printf '        </%s>\n' "$kind"
}

# grant NAME CERT "PUBLISH TOPICS" "SUBSCRIBE TOPICS" ["PUBLISH PARTITIONS" ["SUBSCRIBE
# PARTITIONS"]]: one <grant>, default DENY.
grant() {
  local name=$1 cert=$2 pub=$3 sub=$4 pub_parts=${5:-} sub_parts=${6:-}
  printf '    <grant name="%s">\n      <subject_name>%s</subject_name>\n' "$name" "$(subject_of "$cert")"
  printf '      <validity>\n        <not_before>%s</not_before>\n        <not_after>%s</not_after>\n      </validity>\n' \
    "$NOT_BEFORE" "$NOT_AFTER"
  printf '      <allow_rule>\n        <domains><id_range><min>0</min><max>232</max></id_range></domains>\n'
  if [ -n "$pub" ]; then criteria publish "$pub" "$pub_parts"; fi
  if [ -n "$sub" ]; then criteria subscribe "$sub" "$sub_parts"; fi
  printf '      </allow_rule>\n      <default>DENY</default>\n    </grant>\n'
}

permissions_xml() {
  printf '<?xml version="1.0" encoding="UTF-8"?>\n'
  printf '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"\n'
  printf '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">\n'
  printf '  <permissions>\n'
  cat
  printf '  </permissions>\n</dds>\n'
}

# sign DIR IN OUT: S/MIME (text/plain, as DDS Security section 9.4.1.3 asks) by DIR's CA.
sign() {
  openssl smime -sign -text -in "$2" -out "$3" -signer "$1/ca.cert.pem" -inkey "$1/ca.key.pem"
}

# Topic sets (dds/DdsContext.h names).
SENSOR_MODEL="tessera/sensor_model"
# What a sensor process writes in its own partitions: its models and its source
# counters (tessera/source_status, which fusion checks against the partition too).
SENSOR_OUT="$SENSOR_MODEL tessera/source_status"
# What it reads from a ROS 2 robot, in the default partition: scans, transforms,
# odometry and camera topics (rt/camera/* is a pattern: depth images, camera info).
SENSOR_IN="rt/scan rt/tf rt/tf_static rt/odom rt/camera/*"
# The partitions of tessera/sensor_model (dds/SensorIdentity.h): a sensor identity's
# own ids, and every sensor for fusion.
sensor_ids() { printf 'tessera.sensor.%s tessera.sensor.%s-*' "$1" "$1"; }
ANY_SENSOR="tessera.sensor.*"
FUSION_OUT="tessera/grid tessera/map_update tessera/fusion_status tessera/sensor_status rt/map rt/map_updates rt/*/map rt/*/map_updates"

make_ca "$OUT" "Tessera test CA"
for n in sensor sensor2 fusion gateway observer; do make_identity "$OUT" "$n"; done
{
  grant sensor "$OUT/sensor.cert.pem" "$SENSOR_OUT" "$SENSOR_IN" "$(sensor_ids sensor)"
  grant sensor2 "$OUT/sensor2.cert.pem" "$SENSOR_OUT" "$SENSOR_IN" "$(sensor_ids sensor2)"
  grant fusion "$OUT/fusion.cert.pem" "$FUSION_OUT" "$SENSOR_OUT" "" "$ANY_SENSOR"
  grant gateway "$OUT/gateway.cert.pem" "" "$FUSION_OUT"
  grant observer "$OUT/observer.cert.pem" "" "tessera/fusion_status"
} | permissions_xml >"$OUT/permissions.xml"
cp "$HERE/governance.xml" "$OUT/governance.xml"
sign "$OUT" "$OUT/governance.xml" "$OUT/governance.p7s"
sign "$OUT" "$OUT/permissions.xml" "$OUT/permissions.p7s"

# The intruder: a complete, self-consistent set under a CA nobody else trusts.
mkdir -p "$OUT/intruder"
make_ca "$OUT/intruder" "Intruder CA"
make_identity "$OUT/intruder" intruder
grant intruder "$OUT/intruder/intruder.cert.pem" "$SENSOR_OUT $FUSION_OUT" "$SENSOR_OUT $SENSOR_IN $FUSION_OUT" "*" "*" |
  permissions_xml >"$OUT/intruder/permissions.xml"
cp "$HERE/governance.xml" "$OUT/intruder/governance.xml"
sign "$OUT/intruder" "$OUT/intruder/governance.xml" "$OUT/intruder/governance.p7s"
sign "$OUT/intruder" "$OUT/intruder/permissions.xml" "$OUT/intruder/permissions.p7s"
rm -f "$OUT"/*.srl "$OUT"/intruder/*.srl

# Certificates and signed documents are public; keys stay 0600.
chmod 0644 "$OUT"/*.pem "$OUT"/*.p7s "$OUT"/*.xml "$OUT"/intruder/*.pem "$OUT"/intruder/*.p7s "$OUT"/intruder/*.xml
chmod 0600 "$OUT"/*.key.pem "$OUT"/intruder/*.key.pem
echo "make-test-ca: test CA, identities (sensor sensor2 fusion gateway observer; intruder/ under another CA) in $OUT"
