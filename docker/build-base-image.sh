#!/usr/bin/env bash
# Build Footfall's local base image from a Debian rootfs, for machines where
# no container image can be pulled (no registry), only Debian's packages.
#
#   docker/build-base-image.sh            build it unless it already exists; print its tag
#   docker/build-base-image.sh --force    build it again even if it exists
#
# The rootfs is made by debootstrap (Debian bookworm, minbase variant) with the
# packages the Footfall image needs: Python 3.11 with venv and pip, and Mesa's
# EGL/GL libraries for moderngl's headless llvmpipe backend. `docker import`
# turns it into an image tagged footfall-base:bookworm-<hash>, where <hash> is
# a content hash of this script (suite, variant, package list and image
# settings all live in it), so an edit here makes a new tag and an unchanged
# script reuses the image already on the machine. The tag footfall-base:local
# always points at the newest build.
#
# The image trusts the same extra certificate authorities as this machine
# (every *.crt in /usr/local/share/ca-certificates, e.g. a proxy's), so that
# pip inside `docker build` reaches PyPI wherever the host's pip does; their
# content is part of the hash. Nothing of them goes into the repository.
#
# Use it with:  docker build --build-arg BASE_IMAGE="$(docker/build-base-image.sh)" .
#
# Needs root (debootstrap, chroot), debootstrap (installed with apt-get when
# missing) and a Docker engine. Progress goes to stderr, the tag to stdout.
set -euo pipefail

suite=bookworm
variant=minbase
mirror=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
packages=(
  ca-certificates
  python3 python3-venv python3-pip
  libegl1 libgl1 libegl-mesa0
)
repository=footfall-base

say() { printf '[footfall base image] %s\n' "$*" >&2; }

force=0
case "${1:-}" in
  "") ;;
  --force) force=1 ;;
  -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "usage: $0 [--force]" >&2; exit 2 ;;
esac

extra_ca_dir=/usr/local/share/ca-certificates
extra_cas=()
if [ -d "$extra_ca_dir" ]; then
  while IFS= read -r -d '' certificate; do extra_cas+=("$certificate"); done \
    < <(find "$extra_ca_dir" -maxdepth 1 -type f -name '*.crt' -print0 | LC_ALL=C sort -z)
fi
script_hash=$({ cat "$0"; [ ${#extra_cas[@]} -eq 0 ] || cat "${extra_cas[@]}"; } \
  | sha256sum | cut -c1-12)
tag="$repository:$suite-$script_hash"

if [ "$force" -eq 0 ] && docker image inspect "$tag" >/dev/null 2>&1; then
  say "reusing $tag (already built from this script)"
  docker tag "$tag" "$repository:local"
  echo "$tag"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "$0: debootstrap needs root (run it as root or with sudo)" >&2
  exit 2
fi
if ! command -v debootstrap >/dev/null 2>&1; then
  say "installing debootstrap"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
fi

rootfs=$(mktemp -d /var/tmp/footfall-rootfs.XXXXXX)
cleanup() { rm -rf --one-file-system "$rootfs"; }
trap cleanup EXIT

started=$(date +%s)
include=$(IFS=,; echo "${packages[*]}")
say "debootstrap $suite ($variant) with $include into $rootfs (a few minutes)"
debootstrap --variant="$variant" --include="$include" "$suite" "$rootfs" "$mirror" \
  > "$rootfs.log" 2>&1 || { tail -n 30 "$rootfs.log" >&2; rm -f "$rootfs.log"; exit 1; }
rm -f "$rootfs.log"
bootstrapped=$(date +%s)

# Slim the tree: package caches and lists, docs and man pages are not needed
# at run time (apt-get update restores the lists when a derived image wants them).
rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* \
  "$rootfs"/usr/share/doc/* "$rootfs"/usr/share/man/* "$rootfs"/usr/share/info/* \
  "$rootfs"/var/log/*.log "$rootfs"/tmp/*
printf 'deb %s %s main\ndeb %s %s-updates main\n' "$mirror" "$suite" "$mirror" "$suite" \
  > "$rootfs/etc/apt/sources.list"
if [ ${#extra_cas[@]} -gt 0 ]; then
  say "adding ${#extra_cas[@]} extra CA certificate(s) from $extra_ca_dir"
  cp "${extra_cas[@]}" "$rootfs/usr/local/share/ca-certificates/"
  chroot "$rootfs" update-ca-certificates >/dev/null 2>&1
fi

say "docker import as $tag"
tar --numeric-owner -C "$rootfs" -c . | docker import \
  --change 'ENV LANG=C.UTF-8' \
  --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
  --change 'ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt' \
  --change 'ENV SSL_CERT_FILE=/etc/ssl/certs/ca-certificates.crt' \
  --change 'CMD ["/bin/bash"]' \
  --message "footfall base: debootstrap $suite $variant + $include" \
  - "$tag" >/dev/null
docker tag "$tag" "$repository:local"
finished=$(date +%s)
say "built $tag: debootstrap $((bootstrapped - started)) s, import $((finished - bootstrapped)) s"
echo "$tag"
