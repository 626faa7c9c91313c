# Builds and runs tests/consumer as a host would (cmake -P, from CTest; consumer_tests.cmake).
#   -DMODE=find_package      installs the chainshift build tree BUILD_DIR into WORK_DIR/prefix
#                            (cmake --install: the libraries it already built, nothing recompiled),
#                            then builds the consumer against it with find_package(chainshift).
#   -DMODE=add_subdirectory  builds the consumer with add_subdirectory(SOURCE_DIR): chainshift's
#                            libraries only, compiled again in WORK_DIR (through ccache when LAUNCHER
#                            is set; WORK_DIR keeps its name, so a second run hits the cache).
# Other variables: SOURCE_DIR (the checkout), WORK_DIR, GENERATOR, CXX_COMPILER, LAUNCHER, CCACHE_DIR.
cmake_minimum_required(VERSION 3.22)

function(step)
  string(REPLACE ";" " " shown "${ARGN}")
  message(STATUS "consumer: ${shown}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer: failed (${rc}): ${shown}")
  endif()
endfunction()

# Hash paths inside the checkout relative to the compiling folder, as scripts/build.sh does.
if(LAUNCHER)
  if(NOT DEFINED ENV{CCACHE_DIR} AND CCACHE_DIR)
    set(ENV{CCACHE_DIR} ${CCACHE_DIR})
  endif()
  if(NOT DEFINED ENV{CCACHE_BASEDIR})
    set(ENV{CCACHE_BASEDIR} ${SOURCE_DIR})
  endif()
  set(ENV{CCACHE_NOHASHDIR} true)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()

set(app ${WORK_DIR}/app)
file(REMOVE_RECURSE ${app})
set(configure ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/consumer -B ${app} -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX_COMPILER} ${launcher})

if(MODE STREQUAL "find_package")
  set(prefix ${WORK_DIR}/prefix)
  file(REMOVE_RECURSE ${prefix})
  step(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
  foreach(file lib/cmake/chainshift/chainshift-config.cmake lib/cmake/chainshift/chainshift-config-version.cmake
               include/chainshift/retarget.h share/doc/chainshift/LICENSE)
    if(NOT EXISTS ${prefix}/${file})
      message(FATAL_ERROR "consumer: the install has no ${file}")
    endif()
  endforeach()
  step(${configure} -DCMAKE_PREFIX_PATH=${prefix})
elseif(MODE STREQUAL "add_subdirectory")
  step(${configure} -DCHAINSHIFT_SOURCE_DIR=${SOURCE_DIR})
else()
  message(FATAL_ERROR "consumer: MODE must be find_package or add_subdirectory, not '${MODE}'")
endif()
step(${CMAKE_COMMAND} --build ${app} --parallel 2)
step(${app}/consumer ${SOURCE_DIR}/tests/data)
