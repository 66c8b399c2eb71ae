#!/usr/bin/env bash

python agent.py --evaluation $AGENT_EVALUATION_TYPE $@
