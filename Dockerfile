# The spring-mass walker for a classroom: dashboard, REST API and 3D scene on one port (8000).
#
#   docker build -t spring-mass-walker .
#   docker run -p 8000:8000 spring-mass-walker        # then open http://<this machine>:8000
#
# Two stages: `build` makes a virtualenv with the project and its `server` extras (pip, setuptools
# and the source tree stay behind); the final image gets only that virtualenv, runs as an
# unprivileged user, and needs no network at run time (plotly.js and viser's client are inside
# their Python packages). The numba cache is warmed at build time, so the first simulation a
# student asks for is not a 10-second compile.
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore
# The virtualenv has no pip of its own: the base image's pip installs into it (--python).
RUN python -m venv --without-pip /opt/walker
WORKDIR /src
# Dependencies first, from pyproject.toml alone (empty packages stand in for the code), so that
# editing the code does not re-download numpy, scipy, numba and friends.
COPY pyproject.toml README.md ./
RUN mkdir walker_core server \
 && touch walker_core/__init__.py server/__init__.py \
 && pip --python /opt/walker/bin/python install '.[server]' \
 && pip --python /opt/walker/bin/python uninstall -y spring-mass-walker \
 && rm -rf walker_core server build
COPY walker_core walker_core
COPY server server
# server/webui is a link to ../webui: the wheel takes the files from there as package data.
COPY webui webui
# The test suites of scipy, numpy and numba (about 65 MB) are never imported at run time.
RUN pip --python /opt/walker/bin/python install --no-deps . \
 && pip --python /opt/walker/bin/python check \
 && find /opt/walker/lib/python3*/site-packages/scipy /opt/walker/lib/python3*/site-packages/numpy \
         /opt/walker/lib/python3*/site-packages/numba -type d -name tests -prune -exec rm -rf {} +

FROM ${BASE_IMAGE}
ENV PATH=/opt/walker/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    NUMBA_CACHE_DIR=/var/cache/walker/numba \
    MPLCONFIGDIR=/var/cache/walker/matplotlib
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin walker \
 && mkdir -p /var/cache/walker/numba /var/cache/walker/matplotlib \
 && chown -R walker:walker /var/cache/walker
COPY --from=build /opt/walker /opt/walker
COPY scripts/warm_cache.py /opt/walker/share/warm_cache.py
USER walker
WORKDIR /home/walker
# Compile every numba kernel once, as the runtime user, into NUMBA_CACHE_DIR.
RUN python /opt/walker/share/warm_cache.py
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
  CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status != 200)"]
CMD ["walker", "serve", "--host", "0.0.0.0", "--port", "8000"]
