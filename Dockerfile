# wmrlab image. Docker's engine does not run on our CI machines, so every step here calls the
# same scripts CI runs (scripts/setup, scripts/test): what CI exercises is what this builds.

# --- build and test ----------------------------------------------------------------------
FROM debian:12 AS build
WORKDIR /src
# .git stays out of the context (.dockerignore), so the revision stored with every run comes in
# as a build argument: docker build --build-arg WMRLAB_GIT_REVISION=$(git describe --always --dirty) .
ARG WMRLAB_GIT_REVISION=unknown
COPY . .
RUN bash scripts/test < /dev/null

# --- runtime: the binary, the dashboard, the presets and the studies ----------------------------------
FROM debian:12-slim AS runtime
COPY scripts/setup /tmp/setup
RUN bash /tmp/setup --runtime && rm -rf /var/lib/apt/lists/* /tmp/setup
RUN useradd --system --create-home --home-dir /home/wmrlab wmrlab \
 && mkdir -p /data && chown wmrlab /data
COPY --from=build /src/build/wmrlab /opt/wmrlab/bin/wmrlab
COPY --from=build /src/presets /opt/wmrlab/presets
COPY --from=build /src/studies /opt/wmrlab/studies
COPY --from=build /src/web /opt/wmrlab/web
# The Python client, so that an allowlisted Python controller can `import wmrlab` in the image.
COPY --from=build /src/clients/python /opt/wmrlab/python
USER wmrlab
VOLUME /data
EXPOSE 8080
# Listening beyond loopback requires a token: run with -e WMRLAB_TOKEN=... (the server refuses
# to start on 0.0.0.0 without one, and then requires it on every mutating route).
ENV WMRLAB_HOST=0.0.0.0 WMRLAB_PORT=8080 WMRLAB_DATA_DIR=/data WMRLAB_PRESETS_DIR=/opt/wmrlab/presets \
    WMRLAB_STUDIES_DIR=/opt/wmrlab/studies \
    PYTHONPATH=/opt/wmrlab/python
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 && printf "GET /api/health HTTP/1.0\r\nHost: localhost\r\n\r\n" >&3 && grep -q "\"status\":\"ok\"" <&3'
ENTRYPOINT ["/opt/wmrlab/bin/wmrlab"]
CMD ["serve", "--web", "/opt/wmrlab/web"]
