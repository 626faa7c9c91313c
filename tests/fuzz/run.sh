#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang (ASan + UBSan) into build-fuzz/ and runs each for N
# seconds (default 20), starting from the seed corpora in tests/fuzz/corpus (left untouched: new
# inputs go to build-fuzz/corpus/<reader>). A crash, a leak, a sanitizer report or an escaped
# exception stops that harness, keeps the input in build-fuzz/artifacts/ and makes the script fail.
# clang and its runtimes are installed when missing (scripts/setup.sh --fuzz); a machine without
# them fails, it never skips. One line per harness says how many inputs it ran.
#
#   bash tests/fuzz/run.sh                 # 20 s per harness
#   bash tests/fuzz/run.sh 3600            # an hour each
#   JOBS=2 bash tests/fuzz/run.sh 600 bvh  # one harness, two fuzzing processes
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-20}
shift || true
readers=("$@")
[ ${#readers[@]} -gt 0 ] || readers=(bvh glb gltf settings mapping)
dir=${FUZZ_BUILD_DIR:-build-fuzz}
jobs=${JOBS:-1}

bash scripts/setup.sh --fuzz
if ! command -v clang++ >/dev/null; then
  echo "fuzz: clang++ not found after scripts/setup.sh --fuzz; nothing built" >&2
  exit 1
fi
targets=()
for r in "${readers[@]}"; do targets+=("fuzz_$r"); done
build_start=$(date +%s)
CC=clang CXX=clang++ BUILD_TARGET="${targets[*]}" bash scripts/build.sh "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCHAINSHIFT_FUZZ=ON -DCHAINSHIFT_SANITIZE=ON -DCHAINSHIFT_WERROR=OFF -DCHAINSHIFT_BUILD_TESTS=OFF \
  -DCHAINSHIFT_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link
echo "fuzz: harnesses built in $(( $(date +%s) - build_start )) s"

dict_of() { case $1 in bvh) echo bvh ;; glb|gltf) echo gltf ;; *) echo json ;; esac; }
root=$PWD
out=$(cd "$dir" && pwd)
mkdir -p "$out/artifacts"
parallel=()
[ "$jobs" -gt 1 ] && parallel=(-jobs="$jobs" -workers="$jobs")
# The harnesses' input files: in memory when /dev/shm exists, removed at the end.
CHAINSHIFT_FUZZ_WORK=$(mktemp -d /dev/shm/chainshift_fuzz.XXXXXX 2>/dev/null || mktemp -d)
export CHAINSHIFT_FUZZ_WORK
trap 'rm -rf "$CHAINSHIFT_FUZZ_WORK"' EXIT
status=0
summary=()
for r in "${readers[@]}"; do
  mkdir -p "$out/corpus/$r" "$out/logs/$r"
  echo "fuzz: $r for ${seconds}s"
  rm -f "$out/logs/$r"/*.log
  set +e
  # From logs/<reader>: with -jobs, libFuzzer writes each process's fuzz-N.log into the current folder.
  (cd "$out/logs/$r" && "$out/tests/fuzz/fuzz_$r" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    "${parallel[@]}" -dict="$root/tests/fuzz/dict/$(dict_of "$r").dict" -artifact_prefix="$out/artifacts/${r}_" \
    -print_final_stats=1 "$out/corpus/$r" "$root/tests/fuzz/corpus/$r" >"$out/logs/$r/main.log" 2>&1)
  rc=$?
  set -e
  grep -hE "ERROR|SUMMARY|Test unit written" "$out/logs/$r"/*.log || true
  # One count per fuzzing process: the total is their sum.
  runs=$(cat "$out/logs/$r"/*.log | sed -n 's/^stat::number_of_executed_units: *//p' | awk '{s += $1} END {print s + 0}')
  kept=$(find "$out/corpus/$r" -type f | wc -l)
  if [ $rc -ne 0 ]; then
    echo "fuzz: $r FAILED (exit $rc; see $dir/logs/$r/ and $dir/artifacts/)" >&2
    summary+=("$r: FAILED after $runs executions (exit $rc)")
    status=1
  else
    summary+=("$r: $runs executions in $seconds s ($(( runs / (seconds > 0 ? seconds : 1) ))/s), no finding ($kept inputs in $dir/corpus/$r)")
  fi
done
for line in "${summary[@]}"; do echo "fuzz: $line"; done
exit $status
