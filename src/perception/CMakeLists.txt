# perception: sources and tests are globbed so that several engineers can add files at once.
file(GLOB ODIL_PERCEPTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_PERCEPTION_SOURCES)
  return()
endif()
odil_module(perception SOURCES ${ODIL_PERCEPTION_SOURCES}
            DEPS odil::geometry odil::config odil::camera ${OpenCV_LIBS} PRIVATE_DEPS Open3D::Open3D)
file(GLOB ODIL_PERCEPTION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_PERCEPTION_TESTS AND ODIL_BUILD_TESTS)
  odil_test(perception_test SOURCES ${ODIL_PERCEPTION_TESTS} DEPS odil::perception)
endif()
# Tests on rendered scenes (sim::World as the data source; ground truth only for checking).
file(GLOB ODIL_PERCEPTION_SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_simtest.cc)
if(ODIL_PERCEPTION_SIM_TESTS AND ODIL_BUILD_TESTS)
  odil_test(perception_sim_test SOURCES ${ODIL_PERCEPTION_SIM_TESTS}
            DEPS odil::perception odil::sim LABELS sim)
endif()
# XFeat's backbone runs through OpenCV DNN (issue 8); only perception needs the dnn module.
find_package(OpenCV REQUIRED COMPONENTS dnn)
target_link_libraries(odil_perception PRIVATE opencv_dnn)
# OpenMP's API, to run Open3D on one thread (random_seed.h: deterministic sums); with clang
# (the fuzz build configures every module) it needs libomp-dev (scripts/install-deps.sh).
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(odil_perception PRIVATE OpenMP::OpenMP_CXX)
# The ONNX reference test runs tests/reference/run_onnx.js from the source tree.
if(TARGET perception_test)
  target_compile_definitions(perception_test PRIVATE ODIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
