# coordination: the dual-arm coordination paradigm and trajectory adaptation (Eq. 1).
file(GLOB ODIL_COORDINATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_COORDINATION_SOURCES)
  return()
endif()
odil_module(coordination SOURCES ${ODIL_COORDINATION_SOURCES}
            DEPS odil::geometry odil::robot odil::kinematics odil::planning Eigen3::Eigen)
file(GLOB ODIL_COORDINATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_COORDINATION_TESTS AND ODIL_BUILD_TESTS)
  odil_test(coordination_test SOURCES ${ODIL_COORDINATION_TESTS} DEPS odil::coordination)
endif()
