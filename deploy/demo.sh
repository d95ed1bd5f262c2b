#!/usr/bin/env bash
# The README's first command: set up, build, and run `tessera demo` (simulated car
# park with four SICK LMS-291 by default). Arguments go to `tessera demo`, e.g.
#   bash deploy/demo.sh --log ../shared/data/intel-lab/intel-corrected.log.gz
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/deploy/build.sh" >&2
exec "${TESSERA_BUILD_DIR:-$root/build}/app/tessera" demo "$@"
