# Sourced by the container tests: rootful, daemonless podman whose configuration,
# storage and state all live in one folder of the test, so that a run leaves the
# host as it found it.
#
#   podman_env_setup DIR    # writes DIR/containers.conf and DIR/storage.conf, exports them
#   podman_env_teardown DIR # removes every container and image, unmounts, removes
#                           # what podman created outside DIR
# runc and cgroupfs (no systemd needed); nofile and nproc limits for DDS processes;
# netavark for the networks a test creates (host networking needs none).
podman_env_setup() {
  local D="$1" p
  _podman_env_created=()
  for p in /var/lib/containers /run/containers /run/runc /dev/shm/libpod_lock; do
    [ -e "$p" ] || _podman_env_created+=("$p")
  done
  cat >"$D/containers.conf" <<CONF
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]
log_driver = "k8s-file"
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
events_logfile_path = "$D/events.log"
tmp_dir = "$D/tmp"
volume_path = "$D/volumes"
static_dir = "$D/libpod"
[network]
network_backend = "netavark"
network_config_dir = "$D/networks"
CONF
  cat >"$D/storage.conf" <<CONF
[storage]
driver = "overlay"
runroot = "$D/run"
graphroot = "$D/storage"
CONF
  export CONTAINERS_CONF="$D/containers.conf" CONTAINERS_STORAGE_CONF="$D/storage.conf"
}

podman_env_teardown() {
  local D="$1" p
  if [ -f "$D/containers.conf" ]; then
    podman rm -a -f -t 1 >/dev/null 2>&1
    podman rmi -a -f >/dev/null 2>&1
    podman system reset -f >/dev/null 2>&1
  fi
  # Overlay mounts left under the storage (a killed build) would keep rm from working.
  awk -v d="$D" 'index($2, d) == 1 {print $2}' /proc/mounts | sort -r | while read -r m; do umount -l "$m"; done
  for p in "${_podman_env_created[@]}"; do rm -rf "$p"; done
}
