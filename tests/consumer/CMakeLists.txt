# A host project that uses chainshift the two ways the README shows:
#   cmake -S tests/consumer -B B -DCMAKE_PREFIX_PATH=PREFIX          find_package() on an installed prefix
#   cmake -S tests/consumer -B B -DCHAINSHIFT_SOURCE_DIR=CHECKOUT    add_subdirectory() of a source tree
# tests/consumer/run.cmake drives both for CTest (consumer_find_package, consumer_add_subdirectory).
cmake_minimum_required(VERSION 3.22)
project(chainshift_consumer LANGUAGES CXX)

set(CHAINSHIFT_SOURCE_DIR "" CACHE PATH "A chainshift source tree to add with add_subdirectory(); empty: find_package()")

if(CHAINSHIFT_SOURCE_DIR)
  set(host_launcher "${CMAKE_CXX_COMPILER_LAUNCHER}")
  # EXCLUDE_FROM_ALL: only what the host links is built.
  add_subdirectory(${CHAINSHIFT_SOURCE_DIR} chainshift EXCLUDE_FROM_ALL)
  # As a subproject chainshift builds its libraries only and leaves the host's settings alone.
  foreach(target chainshift core_tests gpu_tests throughput example_realtime_loop)
    if(TARGET ${target})
      message(FATAL_ERROR "consumer: chainshift as a subproject defined '${target}'")
    endif()
  endforeach()
  get_directory_property(host_options COMPILE_OPTIONS)
  get_directory_property(host_link_options LINK_OPTIONS)
  if(host_options OR host_link_options)
    message(FATAL_ERROR "consumer: chainshift added global flags: '${host_options}' '${host_link_options}'")
  endif()
  if(NOT "${CMAKE_CXX_COMPILER_LAUNCHER}" STREQUAL "${host_launcher}")
    message(FATAL_ERROR "consumer: chainshift changed the host's compiler launcher to '${CMAKE_CXX_COMPILER_LAUNCHER}'")
  endif()
else()
  find_package(chainshift 0.1 CONFIG REQUIRED OPTIONAL_COMPONENTS gpu render)
  message(STATUS "consumer: chainshift ${chainshift_VERSION} from ${chainshift_DIR} (gpu: ${chainshift_gpu_FOUND}, render: ${chainshift_render_FOUND})")
endif()

foreach(target chainshift::core chainshift::io)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "consumer: no target ${target}")
  endif()
endforeach()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE chainshift::io)
if(TARGET chainshift::gpu)
  target_link_libraries(consumer PRIVATE chainshift::gpu)
  target_compile_definitions(consumer PRIVATE CONSUMER_WITH_GPU=1)
endif()
if(TARGET chainshift::render)
  target_link_libraries(consumer PRIVATE chainshift::render)
  target_compile_definitions(consumer PRIVATE CONSUMER_WITH_RENDER=1)
endif()
