# onav-agent-slim: onav-agent with only what it loads (docker/README.md, "Image sizes"): 648 MB
# against 1.07 GB. Debian's libtorch1.13 package depends on far more than its library links;
# this stage copies onav-agent, its Cyclone configurations and the closure of the shared
# libraries ldd resolves for it (OpenBLAS through Debian's alternatives included) onto a bare
# base. The client library's headers and static libraries stay in onav-agent (a team building
# its own C++ agent uses that image as its build stage).
#   docker build -f docker/agent-slim.Dockerfile --build-arg BASE=onav-base:bookworm -t onav-agent-slim .
ARG BASE=debian:bookworm-slim
ARG AGENT_IMAGE=onav-agent
FROM ${AGENT_IMAGE} AS full
USER root
# (bookworm's /lib is a link to /usr/lib: each library goes under /usr/lib by the name ldd found)
RUN mkdir -p /slim && \
    ldd /usr/local/bin/onav-agent | awk '$2 == "=>" && $3 ~ /^\// {print $3}' | sort -u | \
      while read -r lib; do \
        dest="/slim$(echo "$lib" | sed 's#^/lib/#/usr/lib/#')"; mkdir -p "$(dirname "$dest")"; cp -L "$lib" "$dest"; \
      done && \
    cp --parents -a /usr/local/bin/onav-agent /usr/local/bin/onav-agent-entrypoint /usr/local/share/onav /slim/

FROM ${BASE}
COPY --from=full /slim/ /
RUN useradd --no-create-home --uid 10002 --home-dir /nonexistent --shell /usr/sbin/nologin agent && \
    onav-agent describe >/dev/null
ENV CYCLONEDDS_URI=file:///usr/local/share/onav/cyclonedds-container.xml \
    ONAV_SERVER=server ONAV_DOMAIN=0 OMP_WAIT_POLICY=passive
USER agent
ENTRYPOINT ["/usr/local/bin/onav-agent-entrypoint"]
