#!/usr/bin/env bash
# Build the Footfall image unless an image of the same content already exists;
# print its tag (footfall:<hash>) on stdout. Progress goes to stderr.
#
#   docker/build-images.sh                      local base (debootstrap), then footfall
#   BASE_IMAGE=python:3.11-slim docker/build-images.sh   a public base instead
#
# <hash> is a content hash of everything that goes into the image: the base
# image's id, Dockerfile, .dockerignore, pyproject.toml, setup.py, README.md
# and every file of the packages (what .dockerignore lets into the context). An unchanged tree reuses the image on the machine; a
# changed one rebuilds, and Docker's layer cache still skips the dependency
# layer unless pyproject.toml changed. The tag footfall:local always points at
# the newest build (docker-compose.yml uses it by default).
set -euo pipefail
cd "$(dirname "$0")/.."

say() { printf '[footfall image] %s\n' "$*" >&2; }

if [ -z "${BASE_IMAGE:-}" ]; then
  BASE_IMAGE=$(docker/build-base-image.sh)
fi
base_id=$(docker image inspect --format '{{.Id}}' "$BASE_IMAGE" 2>/dev/null || true)
if [ -z "$base_id" ]; then
  base_id="$BASE_IMAGE"   # not on the machine yet: docker build pulls it
fi

packages=(footfall solver client server viewer proto evaluation)
content_hash=$(
  {
    printf 'base %s\n' "$base_id"
    sha256sum Dockerfile .dockerignore pyproject.toml README.md
    [ ! -f setup.py ] || sha256sum setup.py
    find "${packages[@]}" -type f ! -path '*/__pycache__/*' ! -name '*.pyc' ! -name '*.so' -print0 \
      | LC_ALL=C sort -z | xargs -0 sha256sum
  } | sha256sum | cut -c1-12
)
tag="footfall:$content_hash"

if docker image inspect "$tag" >/dev/null 2>&1; then
  say "reusing $tag (same content already built)"
else
  started=$(date +%s)
  say "building $tag on $BASE_IMAGE"
  log=$(mktemp /tmp/footfall-image-build.XXXXXX)
  if ! docker build --build-arg BASE_IMAGE="$BASE_IMAGE" -t "$tag" . >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    rm -f "$log"
    exit 1
  fi
  rm -f "$log"
  say "built $tag in $(( $(date +%s) - started )) s"
fi
docker tag "$tag" footfall:local
# Keep the three newest content tags; older ones are only untagged (layers
# still shared with newer images stay, an image a container uses stays).
# (grep finds nothing on a machine with one image: not an error here.)
old_tags=$(docker image ls footfall --format '{{.Tag}}' \
  | { grep -E '^[0-9a-f]{12}$' || true; } | { grep -vx "$content_hash" || true; } | tail -n +3)
for old in $old_tags; do
  docker rmi "footfall:$old" >/dev/null 2>&1 || true
done
echo "$tag"
