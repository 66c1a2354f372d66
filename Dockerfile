# ftsmc browser dashboard.
#   docker build -t ftsmc .
#   docker run --rm -p 8080:8080 ftsmc        then open http://localhost:8080
# The steps are those of a plain install (see docs/dashboard.md): pip install ., run a preset once
# so numba compiles and caches the kernel, then ftsmc serve.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/home/ftsmc/.cache/numba

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin ftsmc

WORKDIR /src
COPY pyproject.toml README.md ./
COPY ftsmc ./ftsmc
COPY core ./core
COPY app ./app
COPY presets ./presets
COPY docs/paper-notes.md ./docs/paper-notes.md
RUN pip install . && rm -rf /src

# Compile and cache the numba kernel as the user that serves, into its own writable cache dir.
USER ftsmc
WORKDIR /home/ftsmc
RUN mkdir -p "$NUMBA_CACHE_DIR" \
    && ftsmc run arm-test2 > /dev/null \
    && python -c "from ftsmc.app.dashboard import warm_up; print(f'warm-up {warm_up():.1f} s')"

EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://localhost:8080/', timeout=4).status == 200 else 1)"]

CMD ["ftsmc", "serve", "--host", "0.0.0.0", "--port", "8080"]
