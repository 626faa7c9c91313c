# Programs an embedder copies from. Built by chainshift's own build (CHAINSHIFT_BUILD_EXAMPLES, on
# when top level) and run by CTest with the tests; this folder also builds on its own against an
# installed chainshift: cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.22)
if(NOT TARGET chainshift::core)
  project(chainshift_examples LANGUAGES CXX)
  find_package(chainshift 0.1 CONFIG REQUIRED OPTIONAL_COMPONENTS gpu)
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

# Inside chainshift's build, its warning flags apply here too.
if(TARGET chainshift_warnings)
  foreach(example example_realtime_loop example_vulkan_embedding)
    if(TARGET ${example})
      target_link_libraries(${example} PRIVATE chainshift_warnings)
    endif()
  endforeach()
endif()

if(CHAINSHIFT_BUILD_TESTS)
  add_test(NAME example_realtime_loop
           COMMAND example_realtime_loop ${CHAINSHIFT_EXAMPLES_DATA}/cmu_01_01.bvh ${CHAINSHIFT_EXAMPLES_DATA}/RobotExpressive.glb)
  set_tests_properties(example_realtime_loop PROPERTIES TIMEOUT 120)
  if(TARGET example_vulkan_embedding)
    set(xdg ${PROJECT_BINARY_DIR}/xdg_runtime)
    file(MAKE_DIRECTORY ${xdg})
    add_test(NAME example_vulkan_embedding
             COMMAND example_vulkan_embedding ${CHAINSHIFT_EXAMPLES_DATA}/cmu_01_01.bvh
                     ${CHAINSHIFT_EXAMPLES_DATA}/cesiumman/CesiumMan.gltf)
    set(environment "XDG_RUNTIME_DIR=${xdg}")
    if(CHAINSHIFT_SANITIZE)
      # LeakSanitizer: only the lavapipe driver's own allocations (tests/gpu/lsan.supp).
      list(APPEND environment "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/gpu/lsan.supp:print_suppressions=0")
    endif()
    set_tests_properties(example_vulkan_embedding PROPERTIES TIMEOUT 300 ENVIRONMENT "${environment}")
    # No Vulkan device (exit code 77) is a skip, except under CI=true, where it fails.
    if(NOT "$ENV{CI}" STREQUAL "true")
      set_tests_properties(example_vulkan_embedding PROPERTIES SKIP_RETURN_CODE 77)
    endif()
  endif()
endif()
