cmake_minimum_required(VERSION 3.22)
project(chainshift VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

# chainshift as the top-level project builds everything (library, command, tests, benchmarks,
# examples) with warnings as errors; added to a host with add_subdirectory() or FetchContent it builds
# the libraries only and sets nothing outside its own targets: no build type, no global compile or
# link flags, no GTest or CLI11 lookup (PROJECT_IS_TOP_LEVEL: CMake 3.21).
option(CHAINSHIFT_BUILD_TESTS "Build the tests (needs GTest and CHAINSHIFT_BUILD_CLI)" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_BUILD_BENCH "Build the benchmarks and studies in bench/" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_BUILD_CLI "Build the chainshift command (needs CLI11)" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_BUILD_EXAMPLES "Build the programs in examples/ (run by CTest with the tests)" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_WERROR "Treat warnings as errors in chainshift's own targets" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_INSTALL "Generate the install rules and the CMake package (find_package(chainshift))" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_CCACHE "Compile chainshift's targets through ccache when it is installed" ${PROJECT_IS_TOP_LEVEL})
option(CHAINSHIFT_SANITIZE "Build chainshift's own targets with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CHAINSHIFT_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only; see tests/fuzz/run.sh)" OFF)

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type (chainshift defaults to Release as the top-level project)" FORCE)
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()
# Directory-scoped: these reach chainshift's targets only, never a host's. Users of the libraries get
# C++20 through chainshift::core's compile features.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# ccache (Debian package ccache, installed by scripts/setup.sh): the scripts keep its cache in a
# folder that outlives the clone (CCACHE_DIR, see scripts/build.sh). A directory variable, so only
# chainshift's targets use it.
if(CHAINSHIFT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(CHAINSHIFT_CCACHE_PROGRAM ccache)
  if(CHAINSHIFT_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CHAINSHIFT_CCACHE_PROGRAM})
  else()
    message(STATUS "chainshift: ccache not found (package ccache): compiling without a cache")
  endif()
endif()

if(CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_BUILD_CLI)
  message(FATAL_ERROR "chainshift: CHAINSHIFT_BUILD_TESTS=ON needs CHAINSHIFT_BUILD_CLI=ON (io_tests and cli_tests run the command)")
endif()

find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
if(CHAINSHIFT_BUILD_CLI)
  find_package(CLI11 REQUIRED)
endif()
if(CHAINSHIFT_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
find_package(assimp REQUIRED)  # FBX reading (Debian: libassimp-dev)
find_package(ZLIB REQUIRED)  # the FBX key scan before assimp (compressed arrays; zlib1g-dev, which libassimp-dev needs)

# chainshift's own flags: warnings (errors with CHAINSHIFT_WERROR) and the sanitizers. Linked
# PRIVATE into chainshift's targets only, and through $<BUILD_INTERFACE:...> into the libraries, so
# neither a host's targets nor the installed package see them.
add_library(chainshift_sanitize INTERFACE)
if(CHAINSHIFT_SANITIZE)
  target_compile_options(chainshift_sanitize INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(chainshift_sanitize INTERFACE -fsanitize=address,undefined)
endif()
add_library(chainshift_warnings INTERFACE)
# -Wno-restrict: GCC 12 reports false positives inside std::string concatenation (GCC bug 105329).
target_compile_options(chainshift_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
  $<$<BOOL:${CHAINSHIFT_WERROR}>:-Werror>)
target_link_libraries(chainshift_warnings INTERFACE chainshift_sanitize)

# Core: data model, sampling, FK, chains, matching, retargeting. No file formats, no Vulkan.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
add_library(chainshift_core ${CORE_SOURCES})
add_library(chainshift::core ALIAS chainshift_core)
set_target_properties(chainshift_core PROPERTIES EXPORT_NAME core)
target_include_directories(chainshift_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(chainshift_core PUBLIC cxx_std_20)
target_link_libraries(chainshift_core PUBLIC glm::glm PRIVATE Threads::Threads $<BUILD_INTERFACE:chainshift_warnings>)

# IO: glTF (tinygltf), BVH, FBX (assimp).
file(GLOB IO_SOURCES CONFIGURE_DEPENDS src/io/*.cpp)
add_library(chainshift_io ${IO_SOURCES})
add_library(chainshift::io ALIAS chainshift_io)
set_target_properties(chainshift_io PROPERTIES EXPORT_NAME io)
target_include_directories(chainshift_io SYSTEM PRIVATE ${TINYGLTF_INCLUDE_DIR})
target_include_directories(chainshift_io PRIVATE src/io)
# Images are kept as raw bytes (never decoded or re-encoded), so no stb_image.
target_compile_definitions(chainshift_io PRIVATE TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)
# nlohmann_json is header-only: a build-tree dependency, not one of the installed package. assimp
# (FBX) is private too, but a static chainshift_io needs it at the host's link: the package config
# finds it (cmake/chainshift-config.cmake.in).
target_link_libraries(chainshift_io PUBLIC chainshift_core
                      PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> assimp::assimp ZLIB::ZLIB $<BUILD_INTERFACE:chainshift_warnings>)

# Command line.
if(CHAINSHIFT_BUILD_CLI)
  file(GLOB CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
  add_executable(chainshift ${CLI_SOURCES})
  target_include_directories(chainshift PRIVATE src/cli)
  target_link_libraries(chainshift PRIVATE chainshift_io nlohmann_json::nlohmann_json CLI11::CLI11 chainshift_warnings)
endif()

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
  # glb_writer_tests.cpp holds the one-pass .glb writer (src/io/gltf_internal.h) to tinygltf's own
  # bytes: the internal header, tinygltf's, and chainshift_io's tinygltf configuration.
  target_include_directories(io_tests PRIVATE src/io)
  target_include_directories(io_tests SYSTEM PRIVATE ${TINYGLTF_INCLUDE_DIR})
  target_compile_definitions(io_tests PRIVATE TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)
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
  set_tests_properties(blender_pose_check PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 2)
endif()

# The Vulkan compute backend (chainshift_gpu when Vulkan and glslangValidator are found).
include(cmake/gpu.cmake)
if(TARGET chainshift_gpu)
  add_library(chainshift::gpu ALIAS chainshift_gpu)
  set_target_properties(chainshift_gpu PROPERTIES EXPORT_NAME gpu)
  target_link_libraries(chainshift_gpu PRIVATE Threads::Threads)
endif()
# The offscreen preview renderer (chainshift_render, `chainshift preview`), on the GPU backend's device.
include(cmake/render.cmake)
# The interactive window (`chainshift view`, GLFW and Dear ImGui) on the preview renderer.
include(cmake/view.cmake)

# Programs an embedder copies from (README: "Using the library"); CTest runs them with the tests.
if(CHAINSHIFT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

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

# install(), the exported chainshift::core / ::io / ::gpu targets and the package config.
if(CHAINSHIFT_INSTALL)
  include(cmake/install.cmake)
endif()

# The package as a host uses it (tests/consumer): built against an install of this build tree with
# find_package(), and against this source tree with add_subdirectory(). Not under the sanitizers:
# they test packaging, which the Release build already covers.
if(CHAINSHIFT_BUILD_TESTS AND CHAINSHIFT_INSTALL AND NOT CHAINSHIFT_SANITIZE)
  include(tests/consumer/consumer_tests.cmake)
endif()

# libFuzzer harnesses (tests/fuzz/run.sh configures a clang build with this on).
if(CHAINSHIFT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
