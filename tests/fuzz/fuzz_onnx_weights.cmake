# perception::onnx::ParseModel (onnx_weights.cc): compiled in alone, since odil::perception would
# bring Open3D and the rest of the perception module to a reader that needs none of it.
odil_fuzz_target(fuzz_onnx_weights
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_onnx_weights.cc
          ${PROJECT_SOURCE_DIR}/src/perception/onnx_weights.cc)
if(TARGET fuzz_onnx_weights_replay)
  target_include_directories(fuzz_onnx_weights_replay PRIVATE ${PROJECT_SOURCE_DIR}/include)
endif()
if(TARGET fuzz_onnx_weights)
  target_include_directories(fuzz_onnx_weights PRIVATE ${PROJECT_SOURCE_DIR}/include)
endif()
