# DDS Security for compose.yaml (docs/SECURITY.md): with it, the server and the agent
# authenticate with the organiser's CA, the agent may read only its own replies and write only
# its own requests, and every observation is encrypted on the wire.
#   docker-compose -f compose.yaml -f compose.secure.yaml up
# Set, beside compose.yaml's variables:
#   ONAV_SECURITY_SERVER  the server's directory of `onav-security init DIR` (DIR/server),
#                         readable by uid 10001                                      required
#   ONAV_SECURITY_AGENT   this agent's directory of `onav-security add-agent DIR NAME`
#                         (DIR/agents/NAME), readable by uid 10002                   required
# The agent's one volume is its own identity, read-only; the CA's key (DIR/ca) is never mounted.
version: "2.4"

services:
  server:
    environment:
      ONAV_SECURITY: /security
    volumes:
      - ${ONAV_SECURITY_SERVER}:/security:ro

  agent:
    environment:
      ONAV_SECURITY: /security
    volumes:
      - ${ONAV_SECURITY_AGENT}:/security:ro
