#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang (ASan + UBSan) into build-fuzz/ and runs each for N
# seconds (default 20), starting from the seed corpora in tests/fuzz/corpus (left untouched: new
# inputs go to build-fuzz/corpus/<reader>). A crash, a leak, a sanitizer report or an escaped
# exception stops that harness, keeps the input in build-fuzz/artifacts/ and makes the script fail.
# clang and its runtimes are installed when missing (scripts/setup.sh --fuzz); a machine without
# them fails, it never skips. One line per harness says how many inputs it ran.
# One class of finding is excluded, for fbx only, and said so on its lines: leaks whose allocation
# stack runs through libassimp.so (LeakSanitizer suppressions in tests/io/lsan.supp, as for
# io_tests). Debian's assimp 5.2.5 leaks its parse tree when its FBX parser throws on a malformed
# file (assimp issue 3421, OSS-Fuzz 24474; partly fixed after 5.2.5), so without the exclusion every
# fbx run stops within seconds on assimp's leak. And a timeout inside assimp (the whole stack below
# read_fbx_bytes in libassimp.so; assimp 5.2.5 hangs on a huge rotation key, issue 4395) is named
# KNOWN ASSIMP HANG on its line with its input, and fbx goes on in a new process. Leaks from
# chainshift's own allocations, crashes (inside assimp too), other timeouts and memory over the
# limit still fail the run.
#
#   bash tests/fuzz/run.sh                 # 20 s per harness
#   bash tests/fuzz/run.sh 3600            # an hour each
#   JOBS=2 bash tests/fuzz/run.sh 600 bvh  # one harness, two fuzzing processes
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-20}
shift || true
readers=("$@")
[ ${#readers[@]} -gt 0 ] || readers=(bvh glb gltf fbx settings mapping armature)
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

# Extra environment of a harness (the exclusion above), and the words its summary line adds.
env_of() { case $1 in fbx) echo "LSAN_OPTIONS=suppressions=$root/tests/io/lsan.supp:print_suppressions=0" ;; *) echo "CHAINSHIFT_FUZZ_READER=$1" ;; esac; }
excluded_of() { case $1 in fbx) echo "; leaks inside libassimp.so excluded (tests/io/lsan.supp: assimp 5.2.5's own)" ;; esac; }
dict_of() { case $1 in bvh) echo bvh ;; glb|gltf) echo gltf ;; fbx) echo fbx ;; armature) echo armature ;; *) echo json ;; esac; }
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
# True when a libFuzzer log ends on a timeout whose innermost chainshift frame is read_fbx_bytes
# (every deeper frame in libassimp.so, the C/C++ runtime or the sanitizer's): a hang in assimp's code.
assimp_hang() {
  grep -q "ERROR: libFuzzer: timeout after" "$1" || return 1
  sed -n '/ERROR: libFuzzer: timeout after/,/^$/p' "$1" | grep -E '^ *#[0-9]+ ' |
    grep -vE 'libassimp\.so|libc\.so|libstdc\+\+|__sanitizer|__asan|__interceptor|__lsan|fuzzer::| in (operator new|operator delete|malloc|calloc|realloc|free)' |
    head -1 | grep -q 'read_fbx_bytes'
}
for r in "${readers[@]}"; do
  mkdir -p "$out/corpus/$r" "$out/logs/$r"
  echo "fuzz: $r for ${seconds}s$(excluded_of "$r")"
  rm -f "$out/logs/$r"/*.log
  # fbx runs as a fresh process a minute (assimp's suppressed leaks are given back at each exit), and
  # a hang inside assimp (assimp_hang: known in 5.2.5, issue 4395: GetRotationKeyframeList loops on a
  # huge rotation key) keeps its input, is reported below and the run goes on in a new process.
  # Every other stop is a failure.
  begin=$(date +%s)
  left=$seconds
  part=0
  hangs=()
  while :; do
    part=$((part + 1))
    chunk=$left
    [ "$r" = fbx ] && [ "$chunk" -gt 60 ] && chunk=60
    set +e
    # From logs/<reader>: with -jobs, libFuzzer writes each process's fuzz-N.log into the current folder.
    (cd "$out/logs/$r" && env "$(env_of "$r")" "$out/tests/fuzz/fuzz_$r" -max_total_time="$chunk" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
      "${parallel[@]}" -dict="$root/tests/fuzz/dict/$(dict_of "$r").dict" -artifact_prefix="$out/artifacts/${r}_" \
      -print_final_stats=1 "$out/corpus/$r" "$root/tests/fuzz/corpus/$r" >"$out/logs/$r/main-$part.log" 2>&1)
    rc=$?
    set -e
    for f in "$out/logs/$r"/fuzz-*.log; do [ -e "$f" ] && mv "$f" "$out/logs/$r/part$part-$(basename "$f")"; done
    if [ $rc -ne 0 ] && [ "$r" = fbx ] && assimp_hang "$out/logs/$r/main-$part.log"; then
      unit=$(sed -n 's/.*Test unit written to //p' "$out/logs/$r/main-$part.log" | tail -1)
      echo "fuzz: fbx: KNOWN ASSIMP HANG (a timeout inside libassimp.so, assimp issue 4395): ${unit:-input not written}; going on" >&2
      hangs+=("${unit:-?}")
      rc=0
    else
      grep -hE "ERROR|SUMMARY|Test unit written" "$out/logs/$r"/*"$part"*.log || true
    fi
    [ $rc -eq 0 ] || break
    left=$((seconds - ($(date +%s) - begin)))
    [ "$left" -gt 0 ] || break
  done
  # One count per fuzzing process: the total is their sum.
  runs=$(cat "$out/logs/$r"/*.log | sed -n 's/^stat::number_of_executed_units: *//p' | awk '{s += $1} END {print s + 0}')
  kept=$(find "$out/corpus/$r" -type f | wc -l)
  rss=$(cat "$out/logs/$r"/*.log | sed -n 's/^stat::peak_rss_mb: *//p' | sort -n | tail -1)
  known=""
  [ ${#hangs[@]} -eq 0 ] || known="; ${#hangs[@]} KNOWN ASSIMP HANG(S), not chainshift's code, inputs kept: ${hangs[*]}"
  if [ $rc -ne 0 ]; then
    echo "fuzz: $r FAILED (exit $rc; see $dir/logs/$r/ and $dir/artifacts/)" >&2
    summary+=("$r: FAILED after $runs executions (exit $rc)$(excluded_of "$r")$known")
    status=1
  else
    summary+=("$r: $runs executions in $seconds s ($(( runs / (seconds > 0 ? seconds : 1) ))/s), no finding in chainshift ($kept inputs in $dir/corpus/$r, peak RSS ${rss:-?} MB)$(excluded_of "$r")$known")
  fi
done
for line in "${summary[@]}"; do echo "fuzz: $line"; done
exit $status
