cmake_minimum_required(VERSION 3.22)
project(chainshift VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(CHAINSHIFT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CHAINSHIFT_WERROR "Treat warnings as errors" ON)
option(CHAINSHIFT_BUILD_TESTS "Build the tests" ON)
option(CHAINSHIFT_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only; see tests/fuzz/run.sh)" OFF)
option(CHAINSHIFT_BUILD_BENCH "Build the benchmarks and studies in bench/" ON)
option(CHAINSHIFT_CCACHE "Compile through ccache when it is installed" ON)

# ccache (Debian package ccache, installed by scripts/setup.sh): the scripts keep its cache in a
# folder that outlives the clone (CCACHE_DIR, see scripts/build.sh).
if(CHAINSHIFT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(CHAINSHIFT_CCACHE_PROGRAM ccache)
  if(CHAINSHIFT_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CHAINSHIFT_CCACHE_PROGRAM})
  else()
    message(STATUS "chainshift: ccache not found (package ccache): compiling without a cache")
  endif()
endif()

find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
find_package(assimp REQUIRED)  # FBX reading (Debian: libassimp-dev)

add_library(chainshift_warnings INTERFACE)
# -Wno-restrict: GCC 12 reports false positives inside std::string concatenation (GCC bug 105329).
target_compile_options(chainshift_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-restrict $<$<BOOL:${CHAINSHIFT_WERROR}>:-Werror>)
if(CHAINSHIFT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Core: data model, sampling, FK, chains, matching, retargeting. No file formats, no Vulkan.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
add_library(chainshift_core ${CORE_SOURCES})
target_include_directories(chainshift_core PUBLIC include)
target_link_libraries(chainshift_core PUBLIC glm::glm PRIVATE chainshift_warnings)

# IO: glTF (tinygltf), BVH, FBX (assimp).
file(GLOB IO_SOURCES CONFIGURE_DEPENDS src/io/*.cpp)
add_library(chainshift_io ${IO_SOURCES})
target_include_directories(chainshift_io SYSTEM PRIVATE ${TINYGLTF_INCLUDE_DIR})
target_include_directories(chainshift_io PRIVATE src/io)
# Images are kept as raw bytes (never decoded or re-encoded), so no stb_image.
target_compile_definitions(chainshift_io PRIVATE TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)
target_link_libraries(chainshift_io PUBLIC chainshift_core PRIVATE nlohmann_json::nlohmann_json assimp::assimp chainshift_warnings)

# Command line.
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(chainshift ${CLI_SOURCES})
target_include_directories(chainshift PRIVATE src/cli)
target_link_libraries(chainshift PRIVATE chainshift_io nlohmann_json::nlohmann_json CLI11::CLI11 chainshift_warnings)

if(CHAINSHIFT_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
  set(CHAINSHIFT_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tests/data)

  file(GLOB CORE_TESTS CONFIGURE_DEPENDS tests/core/*.cpp)
  add_executable(core_tests ${CORE_TESTS})
  # Core tests run the algorithms on the real characters, so they read files through chainshift_io.
  target_link_libraries(core_tests PRIVATE chainshift_io GTest::gtest_main chainshift_warnings)
  target_compile_definitions(core_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CHAINSHIFT_TEST_DATA_DIR}")
  # NO_PRETTY_VALUES: parameterised cases keep the names their generators give (pair and setting
  # names), without CMake appending the parameter's bytes.
  gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)

  file(GLOB IO_TESTS CONFIGURE_DEPENDS tests/io/*.cpp)
  add_executable(io_tests ${IO_TESTS})
  target_link_libraries(io_tests PRIVATE chainshift_io GTest::gtest_main chainshift_warnings)
  target_compile_definitions(io_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CHAINSHIFT_TEST_DATA_DIR}"
    CHAINSHIFT_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/tools" CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>")
  add_dependencies(io_tests chainshift)  # the hostile-input tests run the command too
  set(CHAINSHIFT_IO_TEST_ENV "")
  if(CHAINSHIFT_SANITIZE)  # assimp's own leaks (tests/io/lsan.supp), for io_tests and the commands it runs
    set(CHAINSHIFT_IO_TEST_ENV "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/tests/io/lsan.supp:print_suppressions=0")
  endif()
  gtest_discover_tests(io_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES ENVIRONMENT "${CHAINSHIFT_IO_TEST_ENV}")

  file(GLOB CLI_TESTS CONFIGURE_DEPENDS tests/cli/*.cpp)
  add_executable(cli_tests ${CLI_TESTS})
  target_link_libraries(cli_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json chainshift_warnings)
  # CHAINSHIFT_README: the README of the source tree, checked against every subcommand's --help.
  target_compile_definitions(cli_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CHAINSHIFT_TEST_DATA_DIR}"
    CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>" CHAINSHIFT_README="${CMAKE_CURRENT_SOURCE_DIR}/README.md")
  add_dependencies(cli_tests chainshift)
  gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)

  # Blender plays what we write (scripts/blender_pose_check.sh): skipped (exit 2) without blender,
  # a failure without it under CI=true.
  add_test(NAME blender_pose_check COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/blender_pose_check.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(blender_pose_check PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 2)
endif()

# The Vulkan compute backend.
include(cmake/gpu.cmake)

if(NOT CHAINSHIFT_BUILD_BENCH)
  message(STATUS "chainshift: CHAINSHIFT_BUILD_BENCH=OFF: no benchmark or study programs, no bench_throughput_runs test")
endif()
if(CHAINSHIFT_BUILD_BENCH)
  # Studies and benchmarks: small programs that print their figures.
  add_executable(pairing_study bench/pairing_study.cpp)
  target_link_libraries(pairing_study PRIVATE chainshift_io nlohmann_json::nlohmann_json chainshift_warnings)
  add_executable(weights_study bench/weights_study.cpp)
  target_link_libraries(weights_study PRIVATE chainshift_io nlohmann_json::nlohmann_json chainshift_warnings)
  # Throughput benchmarks.
  include(cmake/bench.cmake)
endif()

# libFuzzer harnesses (tests/fuzz/run.sh configures a clang build with this on).
if(CHAINSHIFT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
