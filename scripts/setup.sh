#!/usr/bin/env bash
# One-step set-up of paintnet in ./.venv (idempotent).
#   bash scripts/setup.sh            # package + viz extras (what the demo needs)
#   bash scripts/setup.sh --dev      # + test tools, and Chromium for the HTML viewer test
# On a CPU-only machine torch==2.13.0 is installed first, so that no dependency can pull a
# multi-GB CUDA build of torch. Set PAINTNET_TORCH to pin another torch (e.g. on a GPU box).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
DEV=0
for a in "$@"; do [ "$a" = "--dev" ] && DEV=1; done
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==${PAINTNET_TORCH:-2.13.0}"
if [ "$DEV" = 1 ]; then
  .venv/bin/python -m pip install -q -e ".[viz,dev]"
  # The HTML viewer is tested in a real headless browser; install Debian's Chromium if we can.
  if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
      || echo "setup: could not install chromium; the browser test will be skipped" >&2
  fi
else
  .venv/bin/python -m pip install -q -e ".[viz]"
fi
echo "setup: paintnet installed in .venv ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
