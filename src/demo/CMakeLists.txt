# demo: the demonstration record and its on-disk format (docs/demo-format.md).
file(GLOB ODIL_DEMO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_DEMO_SOURCES)
  return()
endif()
odil_module(demo SOURCES ${ODIL_DEMO_SOURCES}
            DEPS odil::geometry odil::config odil::camera odil::robot odil::coordination
                 ${OpenCV_LIBS} nlohmann_json::nlohmann_json yaml-cpp)
file(GLOB ODIL_DEMO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_DEMO_TESTS AND ODIL_BUILD_TESTS)
  odil_test(demo_test SOURCES ${ODIL_DEMO_TESTS} DEPS odil::demo)
endif()
