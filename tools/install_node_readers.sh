#!/usr/bin/env bash
# Installs Foxglove's MCAP reader and ROS 2 CDR decoder (pinned in tools/node_readers/package.json) into
# build/node_readers, for test/test_readers.py. Needs node and npm; CI (.ci/run) calls it.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p build/node_readers
cp tools/node_readers/package.json tools/node_readers/read_bag.mjs build/node_readers/
npm install --silent --no-audit --no-fund --prefix build/node_readers >/dev/null
echo "node readers installed in build/node_readers"
