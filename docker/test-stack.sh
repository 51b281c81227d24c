#!/usr/bin/env bash
# Build the images (reusing what is on the machine) and run the docker-compose
# stack test alone: tests/test_docker.py, always tearing the stack down.
#   docker/test-stack.sh [PYTEST ARGS]
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
[ -x .venv/bin/python ] && python=.venv/bin/python
exec "$python" -m pytest -m docker tests/test_docker.py -v --durations=0 "$@"
