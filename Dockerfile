# Footfall: one image for every role (server, client, viewer, probe, keys);
# the compose file picks the role with the command, e.g. `footfall server`.
#
# Elsewhere (a registry reachable):   docker build -t footfall:local .
# On a machine without a registry:    docker/build-images.sh
#   (builds a local Debian base with debootstrap + docker import, then this
#    file with --build-arg BASE_IMAGE=<that base>; see docker/README.md)
#
# Three stages on one base: `runtime` (Python venv with the dependencies),
# `build` (adds a C compiler and builds Footfall's wheel, compiled solver
# kernel included) and the final image (runtime + the wheel, no compiler).
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS runtime
ENV DEBIAN_FRONTEND=noninteractive \
    LANG=C.UTF-8 \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

# Headless OpenGL for the viewer (moderngl on EGL, Mesa llvmpipe). The local
# base image already has these packages; a public Python image gets them here.
RUN set -eu; \
    missing=""; \
    for package in libegl1 libgl1 libegl-mesa0; do \
        dpkg -s "$package" >/dev/null 2>&1 || missing="$missing $package"; \
    done; \
    if [ -n "$missing" ]; then \
        apt-get update -qq; \
        apt-get install -y -qq --no-install-recommends $missing; \
        rm -rf /var/lib/apt/lists/*; \
    fi

# An ordinary user runs everything; /out (viewer output) and /keys (CURVE
# certificates) are volume mount points it owns.
RUN useradd --create-home --uid 1000 --shell /bin/sh footfall \
    && mkdir -p /out /keys \
    && chown footfall:footfall /out /keys

# A virtual environment keeps pip away from the distribution's Python (PEP 668).
RUN python3 -m venv /opt/footfall
ENV PATH=/opt/footfall/bin:$PATH

# Dependencies from pyproject.toml alone, so that a change of source reuses
# this (slow, large) layer and only a change of dependencies reruns it.
COPY pyproject.toml /tmp/footfall-deps/pyproject.toml
RUN python -c "import tomllib; project = tomllib.load(open('/tmp/footfall-deps/pyproject.toml', 'rb'))['project']; print('\n'.join(project['dependencies']))" \
        > /tmp/footfall-deps/requirements.txt \
    && pip install --quiet --upgrade pip \
    && pip install --quiet "setuptools>=68" wheel -r /tmp/footfall-deps/requirements.txt \
    && rm -rf /tmp/footfall-deps


FROM runtime AS build
# A C compiler and Python's headers for the solver's compiled kernel.
RUN set -eu; \
    headers=$(python -c "import os, sysconfig; print(os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')))"); \
    packages="gcc libc6-dev"; \
    [ "$headers" = True ] || packages="$packages python3-dev"; \
    apt-get update -qq; \
    apt-get install -y -qq --no-install-recommends $packages >/dev/null; \
    rm -rf /var/lib/apt/lists/*
COPY . /src/footfall
RUN pip wheel --quiet --no-deps --no-build-isolation --wheel-dir /wheels /src/footfall


FROM runtime
WORKDIR /home/footfall
ENTRYPOINT ["footfall"]
CMD ["--help"]
COPY --from=build /wheels /wheels
RUN pip install --quiet --no-deps /wheels/*.whl \
    && rm -rf /wheels \
    && python -c "from footfall.solver.backends.fast import COMPILED; assert COMPILED, 'no compiled solver kernel'" \
    && python -c "from footfall.solver.planner import ALPHA_TABLE_COMPILED as A, VERTICAL_RANGE_COMPILED as V; from footfall.client.body.kinematics import KINEMATICS_COMPILED as K; from footfall.server.ingest import SCREEN_COMPILED as S; assert A and V and K and S, 'a compiled planner, body or ingest kernel is missing'" \
    && python -c "import importlib.util as u; s = [n for n in ('client', 'evaluation', 'proto', 'server', 'solver', 'viewer') if u.find_spec(n)]; assert not s, f'top-level packages besides footfall: {s}'" \
    && footfall --help >/dev/null
USER footfall
