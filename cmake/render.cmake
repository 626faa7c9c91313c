# The offscreen preview renderer: chainshift_render (src/render, include/chainshift/render.h), a
# client of chainshift_io and chainshift_gpu (it draws on the retargeter's device), never a
# dependency of core. Its GLSL shaders, shaders/render/*.{vert,frag,comp}, are compiled to SPIR-V by
# glslangValidator and embedded as cmake/gpu.cmake does for shaders/retarget.comp. Images: stb_image
# and stb_image_write (Debian libstb-dev). Needs chainshift_gpu; without it or stb the renderer, the
# `preview` subcommand and render_tests are skipped (an error under CI=true).
# The environment (NAME=VALUE...) of every test gtest_discover_tests finds in `target`, through a
# CTest include file (discovery flattens list-valued properties). render_tests and view_tests.
function(chainshift_discovered_tests_environment target)
  set(file ${CMAKE_CURRENT_BINARY_DIR}/${target}_environment.cmake)
  file(WRITE ${file} "if(DEFINED ${target}_TESTS)\n  set_tests_properties(\${${target}_TESTS} PROPERTIES ENVIRONMENT [==[${ARGN}]==])\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${file})
endfunction()

if(NOT TARGET chainshift_gpu)
  return()
endif()
find_path(CHAINSHIFT_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb)
find_library(CHAINSHIFT_STB_LIBRARY stb)
if(NOT CHAINSHIFT_STB_INCLUDE_DIR OR NOT CHAINSHIFT_STB_LIBRARY)
  message(${CHAINSHIFT_GPU_MISSING} "chainshift: stb not found (package libstb-dev): skipping chainshift_render, preview and render_tests")
  return()
endif()

set(CHAINSHIFT_RENDER_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders/render)
file(MAKE_DIRECTORY ${CHAINSHIFT_RENDER_SHADER_DIR})
file(GLOB CHAINSHIFT_RENDER_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/render/*.vert
     ${CMAKE_CURRENT_SOURCE_DIR}/shaders/render/*.frag ${CMAKE_CURRENT_SOURCE_DIR}/shaders/render/*.comp)
file(GLOB CHAINSHIFT_RENDER_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/render/*.h)
set(CHAINSHIFT_RENDER_SHADER_HEADERS)
foreach(shader ${CHAINSHIFT_RENDER_SHADERS})
  get_filename_component(name ${shader} NAME_WE)
  get_filename_component(ext ${shader} EXT)
  string(SUBSTRING ${ext} 1 -1 ext)
  set(header ${CHAINSHIFT_RENDER_SHADER_DIR}/${name}_${ext}_spv.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${CHAINSHIFT_GLSLANG_VALIDATOR} -V --target-env vulkan1.0 --vn ${name}_${ext}_spv -o ${header} ${shader}
    DEPENDS ${shader} ${CHAINSHIFT_RENDER_SHADER_INCLUDES}
    COMMENT "glslangValidator render/${name}.${ext} -> SPIR-V"
    VERBATIM)
  list(APPEND CHAINSHIFT_RENDER_SHADER_HEADERS ${header})
endforeach()
add_custom_target(chainshift_render_shaders DEPENDS ${CHAINSHIFT_RENDER_SHADER_HEADERS})

file(GLOB RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/render/*.cpp)
add_library(chainshift_render ${RENDER_SOURCES} ${CHAINSHIFT_RENDER_SHADER_HEADERS})
add_library(chainshift::render ALIAS chainshift_render)
set_target_properties(chainshift_render PROPERTIES EXPORT_NAME render)  # chainshift::render in the package (cmake/install.cmake)
add_dependencies(chainshift_render chainshift_render_shaders)
# src/gpu: the move-only Vulkan owners and MappedBuffer (vk_handles.h), shared with the backend.
target_include_directories(chainshift_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/render ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu
                           ${CMAKE_CURRENT_SOURCE_DIR}/shaders/render ${CHAINSHIFT_RENDER_SHADER_DIR})
target_include_directories(chainshift_render SYSTEM PRIVATE ${CHAINSHIFT_STB_INCLUDE_DIR})
target_link_libraries(chainshift_render PUBLIC chainshift_io chainshift_gpu PRIVATE ${CHAINSHIFT_STB_LIBRARY}
                      $<BUILD_INTERFACE:chainshift_warnings>)

if(TARGET chainshift)
  target_link_libraries(chainshift PRIVATE chainshift_render)
  target_compile_definitions(chainshift PRIVATE CHAINSHIFT_WITH_RENDER=1)
endif()
if(TARGET cli_tests)  # the README test expects the preview subcommand
  target_compile_definitions(cli_tests PRIVATE CHAINSHIFT_WITH_RENDER=1)
endif()

if(CHAINSHIFT_BUILD_TESTS)
  file(GLOB RENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/render/*.cpp)
  add_executable(render_tests ${RENDER_TESTS})
  target_link_libraries(render_tests PRIVATE chainshift_render GTest::gtest_main chainshift_warnings)
  target_compile_definitions(render_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data"
    CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>")
  add_dependencies(render_tests chainshift)
  gtest_discover_tests(render_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES TIMEOUT 300)
  # The environment, as cmake/gpu.cmake sets it for gpu_tests (a CTest include file: discovery
  # flattens list-valued properties). Under the sanitizers, without leak detection: lavapipe's
  # graphics pipelines keep two allocations (112 bytes) made from JIT code, which LeakSanitizer
  # cannot attribute to the driver's library (no frames to suppress by); ASan's other checks and
  # UBSan stay on, and a Vulkan object we forget is reported by the validation layer at
  # vkDestroyDevice, which fails the tests.
  set(CHAINSHIFT_RENDER_TEST_ENV "XDG_RUNTIME_DIR=${CMAKE_CURRENT_BINARY_DIR}/xdg_runtime")
  if(CHAINSHIFT_SANITIZE)
    list(APPEND CHAINSHIFT_RENDER_TEST_ENV "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  chainshift_discovered_tests_environment(render_tests ${CHAINSHIFT_RENDER_TEST_ENV})
endif()

# Preview throughput (bench/render_bench.cpp); CTest runs one short pass to keep it working.
if(CHAINSHIFT_BUILD_BENCH AND TARGET chainshift)
  add_executable(render_bench bench/render_bench.cpp)
  target_link_libraries(render_bench PRIVATE chainshift_render chainshift_warnings)
  target_compile_definitions(render_bench PRIVATE CHAINSHIFT_BENCH_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data"
    CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>")
  add_dependencies(render_bench chainshift)
  if(CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_SANITIZE)
    add_test(NAME bench_render_runs COMMAND render_bench ${CMAKE_CURRENT_SOURCE_DIR}/tests/data --frames 12 --size 128)
    set_tests_properties(bench_render_runs PROPERTIES TIMEOUT 120 ENVIRONMENT "XDG_RUNTIME_DIR=${CMAKE_CURRENT_BINARY_DIR}/xdg_runtime")
  endif()
endif()
