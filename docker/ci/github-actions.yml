# Leaderboard-style CI for a team's agent (docker/README.md): copy to
# .github/workflows/onav.yml in the team's repository. It builds the team's agent image on
# onav's agent image, plays the minival split against onav's server image and fails the check
# when the agent is significantly worse than the stored baseline (docker/ci/evaluate exits 3).
# Set the repository variable ONAV_REGISTRY to where onav's images are pushed
# (e.g. ghcr.io/your-org) and ONAV_VERSION to the tag; commit the baseline run directory
# (results.json + episodes.jsonl) as onav-baseline/.
name: onav
on: [push, pull_request]
jobs:
  evaluate:
    runs-on: ubuntu-22.04
    timeout-minutes: 45
    steps:
      - uses: actions/checkout@v4
      - name: onav's images and scripts
        run: |
          docker pull "${{ vars.ONAV_REGISTRY }}/onav-server:${{ vars.ONAV_VERSION }}"
          docker pull "${{ vars.ONAV_REGISTRY }}/onav-agent:${{ vars.ONAV_VERSION }}"
          docker tag "${{ vars.ONAV_REGISTRY }}/onav-server:${{ vars.ONAV_VERSION }}" onav-server
          docker tag "${{ vars.ONAV_REGISTRY }}/onav-agent:${{ vars.ONAV_VERSION }}" onav-agent
          git clone --depth 1 --branch "${{ vars.ONAV_VERSION }}" https://github.com/onav/onav.git "$RUNNER_TEMP/onav"
      - name: build the agent image
        run: docker build -t team-agent:ci --build-arg AGENT_IMAGE=onav-agent .
      - name: evaluate against the baseline
        run: |
          "$RUNNER_TEMP/onav/docker/ci/evaluate" team-agent:ci --baseline onav-baseline \
            --out "$RUNNER_TEMP/evaluate" | tee "$GITHUB_STEP_SUMMARY"
      - name: keep the run
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: onav-run
          path: ${{ runner.temp }}/evaluate/run
