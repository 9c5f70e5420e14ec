#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the libFuzzer targets of the decoders with clang (ASan + UBSan) and runs each for
# SECONDS seconds (default 20), seeded with the real captured bytes. Exits non-zero on the first
# crash or invariant violation. Usage: drivers/fuzz/run.sh [SECONDS] [BUILD_DIR]; CI
# (scripts/ci-extra.sh) runs it for 10 s per target. Writes only into BUILD_DIR (default
# build-fuzz): the build, the grown corpora, the logs and any crash artifacts.
set -euo pipefail
seconds=${1:-20}
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${2:-$root/build-fuzz}
jobs=${TAKENS_FUZZ_JOBS:-1}
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DTAKENS_BUILD_FUZZERS=ON -DTAKENS_BUILD_TESTS=OFF -DTAKENS_BUILD_BENCH=OFF ${TAKENS_LAUNCHER:-} >/dev/null
targets=(fuzz_witmotion fuzz_xbus fuzz_hid fuzz_suit)
cmake --build "$build" --target "${targets[@]}" -j"$jobs"

# Seed corpora from the bundled real data.
data=$root/tests/drivers/data
corpus=$build/fuzz-corpus
mkdir -p "$corpus"/{witmotion,xbus,hid,suit}
python3 - "$data" "$corpus" <<'PY'
import sys, pathlib
data, corpus = map(pathlib.Path, sys.argv[1:])
def hexlines(p):
    return [bytes(int(t, 16) for t in l.split()) for l in p.read_text().splitlines()
            if l.strip() and not l.startswith('#')]
xb = hexlines(data / 'mti300-xbus-packets.hex')
for i, m in enumerate(xb):
    (corpus / 'xbus' / f'msg{i:02d}').write_bytes(m)
(corpus / 'xbus' / 'all').write_bytes(b''.join(xb))
for d in ('1', '2'):  # real MTi-G-710 captures (xsens-go, MIT): GNSS-only messages included
    (corpus / 'xbus' / f'xsens-go-{d}').write_bytes((data / 'xsens-go' / d / 'output.bin').read_bytes()[:4096])
wm = bytes.fromhex('55 51 00 00 00 00 00 08 C4 09 7B')
(corpus / 'witmotion' / 'golden').write_bytes(wm * 3)
desc = b''.join(hexlines(data / 'amd-sfh-accel3-report-descriptor.hex'))
report = bytes([1, 2, 4]) + (100).to_bytes(4, 'little', signed=True) * 3 + bytes([0])
(corpus / 'hid' / 'amd').write_bytes(len(desc).to_bytes(2, 'big') + desc + report * 4)
spec = b''.join(hexlines(data / 'sensor-usages-accel3.hex'))  # no report id, 9-byte reports
report = bytes([2, 1]) + (100).to_bytes(2, 'little', signed=True) * 3 + bytes([1])
(corpus / 'hid' / 'spec').write_bytes(len(spec).to_bytes(2, 'big') + spec + report * 4)
(corpus / 'suit' / 'doc').write_bytes(bytes.fromhex(
    '00 04 01 03 07 04 40 42 0F 01 01 01 01 02 64 03 04 3E 01 01 04 10 48 64 00'
    '04 01 02 08 04 80 DE 0F 01 01 01 01 03 10 27 01 05 02 01 03 01 05 0A E8 9C 3B'
    '01 01 01 01 02 08 02 F8 01 01 04 08 7A 2A 00'))
PY

status=0
for t in "${targets[@]}"; do
  name=${t#fuzz_}
  echo "== $t: ${seconds}s"
  if ! "$build/drivers/fuzz/$t" -max_total_time="$seconds" -max_len=4096 -print_final_stats=1 \
       -artifact_prefix="$build/$t-" "$corpus/$name" 2>"$build/$t.log"; then
    echo "!! $t failed; see $build/$t.log"
    tail -30 "$build/$t.log"
    status=1
  fi
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$build/$t.log" || true
  grep -E "^#[0-9]+.*DONE" "$build/$t.log" | tail -1 || true
done
exit $status
