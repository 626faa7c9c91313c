# Throughput benchmarks (issue 6): `throughput [DATA_DIR] [--json]`, see bench/throughput.cpp.
# Reproduce the README's Performance table: bash bench/run.sh (throughput, then bench/bake.sh).
add_executable(throughput bench/throughput.cpp)
target_link_libraries(throughput PRIVATE chainshift_io nlohmann_json::nlohmann_json chainshift_warnings)
target_compile_definitions(throughput PRIVATE CHAINSHIFT_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
find_package(Threads REQUIRED)
target_link_libraries(throughput PRIVATE Threads::Threads)
# GPU figures when the Vulkan backend is part of the build (cmake/gpu.cmake defines chainshift_gpu).
if(TARGET chainshift_gpu)
  target_link_libraries(throughput PRIVATE chainshift_gpu)
  target_compile_definitions(throughput PRIVATE CHAINSHIFT_BENCH_GPU=1)
endif()
# The benchmark itself must keep running (its figures are read by people, not by tests): one quick
# pass with no timing target, outside the sanitizer build (where its figures mean nothing).
if(CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_SANITIZE)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/xdg_runtime)
  add_test(NAME bench_throughput_runs COMMAND throughput ${PROJECT_SOURCE_DIR}/tests/data --min-time 0 --json)
  set_tests_properties(bench_throughput_runs PROPERTIES TIMEOUT 300 ENVIRONMENT "XDG_RUNTIME_DIR=${PROJECT_BINARY_DIR}/xdg_runtime")
endif()
# Output digests over 840 CPU cases (bench/output_digest.cpp): run before and after a refactor that
# must not change behaviour, and diff the two outputs.
add_executable(output_digest bench/output_digest.cpp)
target_link_libraries(output_digest PRIVATE chainshift_io chainshift_warnings)
target_compile_definitions(output_digest PRIVATE CHAINSHIFT_BENCH_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
# Reader benchmark (issue 14): `readers [DATA_DIR] [--fbx FILE]...`, one 2,000-frame clip as BVH, GLB and (given) FBX.
add_executable(readers bench/readers.cpp)
target_link_libraries(readers PRIVATE chainshift_io chainshift_warnings)
target_compile_definitions(readers PRIVATE CHAINSHIFT_BENCH_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
if(CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_SANITIZE)
  add_test(NAME bench_readers_runs COMMAND readers ${CMAKE_SOURCE_DIR}/tests/data --min-time 0)
  set_tests_properties(bench_readers_runs PROPERTIES TIMEOUT 300)
endif()
# Start-up and I/O (issue 13 item 5): `startup [DATA_DIR] [--runs N] [--json]`, the main job as a fresh
# `chainshift retarget` process beside its retarget step, with page faults (bench/startup.cpp).
if(TARGET chainshift)
  add_executable(startup bench/startup.cpp)
  target_link_libraries(startup PRIVATE nlohmann_json::nlohmann_json chainshift_warnings)
  target_compile_definitions(startup PRIVATE CHAINSHIFT_BENCH_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>")
  add_dependencies(startup chainshift)
  if(CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_SANITIZE)
    add_test(NAME bench_startup_runs COMMAND startup ${CMAKE_SOURCE_DIR}/tests/data --runs 1 --device cpu)
    set_tests_properties(bench_startup_runs PROPERTIES TIMEOUT 120)
  endif()
endif()
