# chainshift view: an interactive window (GLFW and Dear ImGui from Debian: libglfw3-dev,
# libimgui-dev) on the preview renderer, compiled into the chainshift command (src/view,
# src/cli/view.cpp), never into the libraries: core, io, gpu and render do not know it. Optional:
# without GLFW or ImGui the command is built without `view` and view_tests are skipped, with a
# message (an error under CI=true, like the GPU backend: cmake/gpu.cmake's CHAINSHIFT_GPU_MISSING).
if(NOT TARGET chainshift_render OR NOT TARGET chainshift)
  return()
endif()
find_package(glfw3 QUIET)
find_path(CHAINSHIFT_IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui)
find_library(CHAINSHIFT_IMGUI_LIBRARY imgui)
if(NOT glfw3_FOUND)
  message(${CHAINSHIFT_GPU_MISSING} "chainshift: GLFW not found (package libglfw3-dev): building chainshift without `view`, skipping view_tests")
  return()
endif()
if(NOT CHAINSHIFT_IMGUI_INCLUDE_DIR OR NOT CHAINSHIFT_IMGUI_LIBRARY OR NOT EXISTS ${CHAINSHIFT_IMGUI_INCLUDE_DIR}/backends/imgui_impl_vulkan.h)
  message(${CHAINSHIFT_GPU_MISSING} "chainshift: Dear ImGui not found (package libimgui-dev): building chainshift without `view`, skipping view_tests")
  return()
endif()
message(STATUS "chainshift: GLFW and Dear ImGui found: chainshift view is built")

add_library(chainshift_imgui INTERFACE)
target_include_directories(chainshift_imgui SYSTEM INTERFACE ${CHAINSHIFT_IMGUI_INCLUDE_DIR} ${CHAINSHIFT_IMGUI_INCLUDE_DIR}/backends)
# The backends from Debian's sources, compiled against the installed headers; where they are not
# shipped, the imgui library's own objects (Debian's libimgui.a holds them too) are linked.
set(CHAINSHIFT_IMGUI_BACKEND_SOURCES /usr/share/doc/libimgui-dev/examples/backends CACHE PATH
    "Folder of imgui_impl_glfw.cpp and imgui_impl_vulkan.cpp")
if(EXISTS ${CHAINSHIFT_IMGUI_BACKEND_SOURCES}/imgui_impl_vulkan.cpp AND EXISTS ${CHAINSHIFT_IMGUI_BACKEND_SOURCES}/imgui_impl_glfw.cpp)
  add_library(chainshift_imgui_backends STATIC ${CHAINSHIFT_IMGUI_BACKEND_SOURCES}/imgui_impl_glfw.cpp
              ${CHAINSHIFT_IMGUI_BACKEND_SOURCES}/imgui_impl_vulkan.cpp)
  target_include_directories(chainshift_imgui_backends SYSTEM PUBLIC ${CHAINSHIFT_IMGUI_INCLUDE_DIR} ${CHAINSHIFT_IMGUI_INCLUDE_DIR}/backends)
  # Their vk* calls go to chainshift_gpu's forwarders to the loader opened at run time (src/gpu/vulkan_loader.cpp).
  target_link_libraries(chainshift_imgui_backends PUBLIC glfw chainshift_gpu)
  target_link_libraries(chainshift_imgui INTERFACE chainshift_imgui_backends)
endif()
# Debian builds imgui against its libstb (stb_truetype, stb_rect_pack: imgui.pc Requires stb).
target_link_libraries(chainshift_imgui INTERFACE ${CHAINSHIFT_IMGUI_LIBRARY} ${CHAINSHIFT_STB_LIBRARY} glfw chainshift_gpu)

file(GLOB VIEW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/view/*.cpp)
target_sources(chainshift PRIVATE ${VIEW_SOURCES})
target_include_directories(chainshift PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/view ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu)
target_link_libraries(chainshift PRIVATE chainshift_imgui)
target_compile_definitions(chainshift PRIVATE CHAINSHIFT_WITH_VIEW=1)
if(TARGET cli_tests)  # the README test expects the view subcommand
  target_compile_definitions(cli_tests PRIVATE CHAINSHIFT_WITH_VIEW=1)
endif()

# view_tests: the window under Xvfb (xvfb-run, Debian xvfb and xauth) on lavapipe, driven by
# --script files. Without xvfb-run they skip (a failure under CI=true).
if(CHAINSHIFT_BUILD_TESTS)
  find_program(CHAINSHIFT_XVFB_RUN xvfb-run)
  file(GLOB VIEW_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/view/*.cpp)
  add_executable(view_tests ${VIEW_TESTS})
  target_link_libraries(view_tests PRIVATE chainshift_render GTest::gtest_main nlohmann_json::nlohmann_json chainshift_warnings)
  target_compile_definitions(view_tests PRIVATE CHAINSHIFT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data"
    CHAINSHIFT_EXE="$<TARGET_FILE:chainshift>" CHAINSHIFT_XVFB_RUN="${CHAINSHIFT_XVFB_RUN}")
  add_dependencies(view_tests chainshift)
  # The Session (src/view/session.cpp, which knows no window) is tested in-process, without a display.
  target_sources(view_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/view/session.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/common.cpp)
  target_include_directories(view_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/view ${CMAKE_CURRENT_SOURCE_DIR}/src/cli)
  target_link_libraries(view_tests PRIVATE CLI11::CLI11)
  # The environment of render_tests (cmake/render.cmake), for the command the tests run.
  set(CHAINSHIFT_VIEW_TEST_ENV "XDG_RUNTIME_DIR=${CMAKE_CURRENT_BINARY_DIR}/xdg_runtime")
  if(CHAINSHIFT_SANITIZE)
    list(APPEND CHAINSHIFT_VIEW_TEST_ENV "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  gtest_discover_tests(view_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES TIMEOUT 120)
  chainshift_discovered_tests_environment(view_tests ${CHAINSHIFT_VIEW_TEST_ENV})
endif()

# The window's frame rate (bench/view_bench.sh); CTest runs a short pass to keep it working.
if(CHAINSHIFT_BUILD_BENCH AND CHAINSHIFT_BUILD_TESTS AND NOT CHAINSHIFT_SANITIZE)
  add_test(NAME bench_view_runs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/view_bench.sh $<TARGET_FILE:chainshift> --frames 10 --size 640x360)
  set_tests_properties(bench_view_runs PROPERTIES TIMEOUT 120 ENVIRONMENT "XDG_RUNTIME_DIR=${CMAKE_CURRENT_BINARY_DIR}/xdg_runtime")
endif()
