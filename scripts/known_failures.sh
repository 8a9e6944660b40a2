#!/usr/bin/env bash
# Which shipped scenarios fail on the default (typical) plant, at IMU-noise seeds 0-3, and whether
# their known_failure marks still hold — one line per run that is not a plain pass:
#   FAIL  fails and is not marked (a new failure: fix it or mark it with the measured reason)
#   KNOWN fails as its known_failure (known_failure_seeds) note says
#   XPASS passes although marked: the mark must go (the suite counts it as a failure)
# Usage: bash scripts/known_failures.sh   (JOBS=N for N processes, default 2)
set -uo pipefail
cd "$(dirname "$0")/.."
.venv/bin/wheelleg suite --seeds 4 --jobs "${JOBS:-2}" | grep -E "^[a-z0-9_]+ +[0-9]+ (FAIL|KNOWN|XPASS) |runs pass"
