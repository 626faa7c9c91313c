# CTest entries for tests/consumer (included by the top-level CMakeLists.txt with the tests on).
# consumer_find_package needs the libraries of this build tree built (it installs them);
# consumer_add_subdirectory compiles them again in its own folder (about 3 minutes of CPU without a
# ccache hit, seconds with one).
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/xdg_runtime)
foreach(mode find_package add_subdirectory)
  add_test(NAME consumer_${mode}
           COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer/${mode} -DGENERATOR=${CMAKE_GENERATOR}
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
                   -DCCACHE_DIR=$ENV{CCACHE_DIR} -P ${CMAKE_CURRENT_LIST_DIR}/run.cmake)
  # Its builds use two cores; XDG_RUNTIME_DIR for the Vulkan loader (the consumer opens a context).
  set_tests_properties(consumer_${mode} PROPERTIES PROCESSORS 2 TIMEOUT 900
                       ENVIRONMENT "XDG_RUNTIME_DIR=${PROJECT_BINARY_DIR}/xdg_runtime")
endforeach()
