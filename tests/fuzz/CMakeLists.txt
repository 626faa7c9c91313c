# libFuzzer harnesses, one per reader (tests/fuzz/run.sh builds and runs them). Only with clang:
# libFuzzer is part of clang's runtime.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "CHAINSHIFT_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); no fuzz harness is built")
  return()
endif()
foreach(reader bvh glb gltf fbx settings mapping armature)
  add_executable(fuzz_${reader} fuzz_${reader}.cpp)
  target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${reader} PRIVATE chainshift_io chainshift_sanitize)
endforeach()
foreach(harness fuzz_mapping fuzz_armature)
  target_compile_definitions(${harness} PRIVATE
    CHAINSHIFT_FUZZ_RIG="${CMAKE_CURRENT_SOURCE_DIR}/corpus/bvh/cesiumman_walk_3frames.bvh")
endforeach()
