#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang (ASan + UBSan) into build-fuzz/ and runs each for N
# seconds (default 20), starting from the seed corpora in tests/fuzz/corpus (left untouched: new
# inputs go to build-fuzz/corpus/<reader>). A crash, a leak, a sanitizer report or an escaped
# exception stops that harness, keeps the input in build-fuzz/artifacts/ and makes the script fail.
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

if ! command -v clang++ >/dev/null; then
  echo "fuzz: clang++ not found (apt-get install clang); nothing built" >&2
  exit 1
fi
if [ ! -f "$dir/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCHAINSHIFT_FUZZ=ON -DCHAINSHIFT_SANITIZE=ON \
    -DCHAINSHIFT_WERROR=OFF -DCHAINSHIFT_BUILD_TESTS=OFF -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link >/dev/null
fi
targets=()
for r in "${readers[@]}"; do targets+=("fuzz_$r"); done
cmake --build "$dir" -j"${BUILD_JOBS:-2}" --target "${targets[@]}"

dict_of() { case $1 in bvh) echo bvh ;; glb|gltf) echo gltf ;; *) echo json ;; esac; }
mkdir -p "$dir/artifacts"
parallel=()
[ "$jobs" -gt 1 ] && parallel=(-jobs="$jobs" -workers="$jobs")
status=0
for r in "${readers[@]}"; do
  mkdir -p "$dir/corpus/$r"
  echo "fuzz: $r for ${seconds}s"
  set +e
  "$dir/tests/fuzz/fuzz_$r" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 "${parallel[@]}" \
    -dict="tests/fuzz/dict/$(dict_of "$r").dict" -artifact_prefix="$dir/artifacts/${r}_" -print_final_stats=1 \
    "$dir/corpus/$r" "tests/fuzz/corpus/$r" >"$dir/fuzz_$r.log" 2>&1
  rc=$?
  set -e
  grep -E "DONE|stat::number_of_executed_units|ERROR|SUMMARY|Test unit written" "$dir/fuzz_$r.log" || true
  if [ $rc -ne 0 ]; then
    echo "fuzz: $r FAILED (exit $rc; see $dir/fuzz_$r.log and $dir/artifacts/)" >&2
    status=1
  fi
done
exit $status
