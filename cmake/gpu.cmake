# The Vulkan compute backend: chainshift_gpu (context, buffers, batched retargeter), the shaders in
# shaders/*.comp compiled to SPIR-V by glslangValidator at build time and embedded as C++ arrays,
# and the gpu_tests conformance binary. Without Vulkan or glslangValidator the GPU targets are
# skipped with a message; everything else builds as before.

find_package(Vulkan QUIET)
find_program(CHAINSHIFT_GLSLANG_VALIDATOR NAMES glslangValidator HINTS "$ENV{VULKAN_SDK}/bin")

# Under CI=true a missing backend is an error, never a silent skip (when chainshift is the top-level
# project: a host's CI decides for itself whether it needs the GPU backend).
if("$ENV{CI}" STREQUAL "true" AND PROJECT_IS_TOP_LEVEL)
  set(CHAINSHIFT_GPU_MISSING FATAL_ERROR)
else()
  set(CHAINSHIFT_GPU_MISSING STATUS)
endif()
if(NOT Vulkan_FOUND)
  message(${CHAINSHIFT_GPU_MISSING} "chainshift: Vulkan not found (package libvulkan-dev): skipping chainshift_gpu and gpu_tests")
  return()
endif()
if(NOT CHAINSHIFT_GLSLANG_VALIDATOR)
  message(${CHAINSHIFT_GPU_MISSING} "chainshift: glslangValidator not found (package glslang-tools): skipping chainshift_gpu and gpu_tests")
  return()
endif()

# shaders/NAME.comp -> ${binary}/generated/shaders/NAME_comp_spv.h holding `const uint32_t NAME_comp_spv[]`.
set(CHAINSHIFT_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders)
file(MAKE_DIRECTORY ${CHAINSHIFT_SHADER_DIR})
file(GLOB CHAINSHIFT_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.comp)
# Headers the shaders include (#include through GL_GOOGLE_include_directive), shared with the C++
# side: shaders/plan_layout.h is the packed plan's layout for both.
file(GLOB CHAINSHIFT_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.h)
set(CHAINSHIFT_SHADER_HEADERS)
foreach(shader ${CHAINSHIFT_SHADERS})
  get_filename_component(name ${shader} NAME_WE)
  set(header ${CHAINSHIFT_SHADER_DIR}/${name}_comp_spv.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${CHAINSHIFT_GLSLANG_VALIDATOR} -V --target-env vulkan1.0 --vn ${name}_comp_spv -o ${header} ${shader}
    DEPENDS ${shader} ${CHAINSHIFT_SHADER_INCLUDES}
    COMMENT "glslangValidator ${name}.comp -> SPIR-V"
    VERBATIM)
  list(APPEND CHAINSHIFT_SHADER_HEADERS ${header})
endforeach()
add_custom_target(chainshift_shaders DEPENDS ${CHAINSHIFT_SHADER_HEADERS})

file(GLOB GPU_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu/*.cpp)
add_library(chainshift_gpu ${GPU_SOURCES} ${CHAINSHIFT_SHADER_HEADERS})
add_dependencies(chainshift_gpu chainshift_shaders)
target_include_directories(chainshift_gpu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu ${CMAKE_CURRENT_SOURCE_DIR}/shaders
                           ${CHAINSHIFT_SHADER_DIR})
# Vulkan's headers only: the loader, libvulkan.so.1, is opened at run time (src/gpu/vulkan_loader.cpp
# defines every vk* entry point chainshift calls as a forwarder to it), so the command starts without
# libvulkan1 installed and `--device cpu` never opens it. Nothing may link Vulkan::Vulkan: a call to an
# entry point the forwarders lack is then a link error (scripts/gen_vulkan_entry_points.py adds it).
target_link_libraries(chainshift_gpu PUBLIC chainshift_core Vulkan::Headers PRIVATE ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:chainshift_warnings>)

if(CHAINSHIFT_BUILD_TESTS)
  file(GLOB GPU_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/gpu/*.cpp)
  add_executable(gpu_tests ${GPU_TESTS})
  target_link_libraries(gpu_tests PRIVATE chainshift_io chainshift_gpu GTest::gtest_main chainshift_warnings)
  target_compile_definitions(gpu_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  # The layout test reads plan_pack.h (src/gpu) and plan_layout.h (shaders): the packed plan itself.
  target_include_directories(gpu_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu ${CMAKE_CURRENT_SOURCE_DIR}/shaders)
  # Vulkan's loader and layers want XDG_RUNTIME_DIR (any writable folder). Under the sanitizers,
  # LeakSanitizer reports allocations the lavapipe driver never frees: the suppressions file names
  # only the driver's library (libvulkan_lvp), never ours; a forgotten vkDestroy* is caught by the
  # validation layer at vkDestroyDevice, which fails the tests.
  set(CHAINSHIFT_GPU_XDG ${CMAKE_CURRENT_BINARY_DIR}/xdg_runtime)
  file(MAKE_DIRECTORY ${CHAINSHIFT_GPU_XDG})
  set(CHAINSHIFT_GPU_TEST_ENV "XDG_RUNTIME_DIR=${CHAINSHIFT_GPU_XDG}")
  if(CHAINSHIFT_SANITIZE)
    list(APPEND CHAINSHIFT_GPU_TEST_ENV "ASAN_OPTIONS=detect_leaks=1"
         "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/tests/gpu/lsan.supp:print_suppressions=0")
  endif()
  gtest_discover_tests(gpu_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES TIMEOUT 600)
  # gtest_discover_tests flattens list-valued PROPERTIES (a second ENVIRONMENT entry would become a
  # property name), so the environment is set by a CTest include file that runs after discovery's.
  set(CHAINSHIFT_GPU_ENV_FILE ${CMAKE_CURRENT_BINARY_DIR}/gpu_tests_environment.cmake)
  # cli_tests too: the chainshift binary opens a Vulkan device for --device gpu|auto.
  file(WRITE ${CHAINSHIFT_GPU_ENV_FILE}
       "foreach(list gpu_tests_TESTS cli_tests_TESTS)\n  if(DEFINED \${list})\n    set_tests_properties(\${\${list}} PROPERTIES ENVIRONMENT [==[${CHAINSHIFT_GPU_TEST_ENV}]==])\n  endif()\nendforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CHAINSHIFT_GPU_ENV_FILE})
endif()

# The command line gets the backend when it is built: src/cli can test CHAINSHIFT_WITH_GPU for
# `--device cpu|gpu|auto` (without Vulkan the macro is absent and the CLI stays CPU-only).
if(TARGET chainshift)
  target_link_libraries(chainshift PRIVATE chainshift_gpu)
  target_compile_definitions(chainshift PRIVATE CHAINSHIFT_WITH_GPU=1)
endif()
