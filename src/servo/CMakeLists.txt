# servo: the 3-VS controller (state machine, control laws). Never includes MuJoCo.
file(GLOB ODIL_SERVO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_SERVO_SOURCES)
  return()
endif()
odil_module(servo SOURCES ${ODIL_SERVO_SOURCES}
            DEPS odil::geometry odil::camera odil::robot odil::kinematics odil::perception
                 odil::estimation Eigen3::Eigen Threads::Threads)
file(GLOB ODIL_SERVO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_SERVO_TESTS AND ODIL_BUILD_TESTS)
  odil_test(servo_test SOURCES ${ODIL_SERVO_TESTS} DEPS odil::servo)
endif()
