# Programs an embedder copies from. Built by chainshift's own build (CHAINSHIFT_BUILD_EXAMPLES, on
# when top level) and run by CTest with the tests; this folder also builds on its own against an
# installed chainshift: cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.22)
if(NOT TARGET chainshift::core)
  project(chainshift_examples LANGUAGES CXX)
  find_package(chainshift 0.1 CONFIG REQUIRED OPTIONAL_COMPONENTS gpu render)
endif()
get_filename_component(CHAINSHIFT_EXAMPLES_DATA ${CMAKE_CURRENT_SOURCE_DIR}/../tests/data ABSOLUTE)

# Load, match, compile a plan, then retarget_frame per displayed frame into a skinning palette.
add_executable(example_realtime_loop realtime_loop.cpp)
target_link_libraries(example_realtime_loop PRIVATE chainshift::io)

# A host-owned VkInstance/VkDevice lent to chainshift; the retarget recorded into the host's
# command buffer and read from the host's buffer.
if(TARGET chainshift::gpu)
  add_executable(example_vulkan_embedding vulkan_embedding.cpp)
  target_link_libraries(example_vulkan_embedding PRIVATE chainshift::io chainshift::gpu)
endif()

# One device for the retarget and the picture: the retargeter writes the pose into the preview
# renderer's pose buffer, the renderer draws it in the same submission, the image becomes a PNG.
if(TARGET chainshift::render)
  add_executable(example_render_frame render_frame.cpp)
  target_link_libraries(example_render_frame PRIVATE chainshift::render)
endif()

# Inside chainshift's build, its warning flags apply here too.
if(TARGET chainshift_warnings)
  foreach(example example_realtime_loop example_vulkan_embedding example_render_frame)
    if(TARGET ${example})
      target_link_libraries(${example} PRIVATE chainshift_warnings)
    endif()
  endforeach()
endif()

if(CHAINSHIFT_BUILD_TESTS)
  add_test(NAME example_realtime_loop
           COMMAND example_realtime_loop ${CHAINSHIFT_EXAMPLES_DATA}/cmu_01_01.bvh ${CHAINSHIFT_EXAMPLES_DATA}/RobotExpressive.glb)
  set_tests_properties(example_realtime_loop PROPERTIES TIMEOUT 120)
  # An example on the Vulkan device: XDG_RUNTIME_DIR for the loader, the sanitizer options given
  # (SANITIZER_ENV), and no device (exit code 77) a skip, except under CI=true, where it fails.
  function(chainshift_vulkan_example_test name timeout)
    cmake_parse_arguments(PARSE_ARGV 2 arg "" "SANITIZER_ENV" "COMMAND")
    set(xdg ${PROJECT_BINARY_DIR}/xdg_runtime)
    file(MAKE_DIRECTORY ${xdg})
    add_test(NAME ${name} COMMAND ${arg_COMMAND})
    set(environment "XDG_RUNTIME_DIR=${xdg}")
    if(CHAINSHIFT_SANITIZE)
      list(APPEND environment "${arg_SANITIZER_ENV}")
    endif()
    set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} ENVIRONMENT "${environment}")
    if(NOT "$ENV{CI}" STREQUAL "true")
      set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
    endif()
  endfunction()
  if(TARGET example_vulkan_embedding)
    # LeakSanitizer: only the lavapipe driver's own allocations (tests/gpu/lsan.supp).
    chainshift_vulkan_example_test(example_vulkan_embedding 300
      SANITIZER_ENV "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/gpu/lsan.supp:print_suppressions=0"
      COMMAND example_vulkan_embedding ${CHAINSHIFT_EXAMPLES_DATA}/cmu_01_01.bvh ${CHAINSHIFT_EXAMPLES_DATA}/cesiumman/CesiumMan.gltf)
  endif()
  if(TARGET example_render_frame)
    # lavapipe's graphics pipelines keep allocations LeakSanitizer cannot attribute (cmake/render.cmake).
    chainshift_vulkan_example_test(example_render_frame 120 SANITIZER_ENV "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1"
      COMMAND example_render_frame ${CHAINSHIFT_EXAMPLES_DATA}/cmu_01_01.bvh ${CHAINSHIFT_EXAMPLES_DATA}/RobotExpressive.glb
              ${CMAKE_CURRENT_BINARY_DIR}/example_render_frame.png --time 3)
  endif()
endif()
