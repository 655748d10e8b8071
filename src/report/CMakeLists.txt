# report: self-contained HTML reports (inline SVG plots, embedded images) and MP4 videos of runs
# (docs/report.md). FFmpeg stays behind this module: nothing else includes its headers.
file(GLOB ODIL_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_REPORT_SOURCES)
  return()
endif()
find_package(PkgConfig REQUIRED)
# GLOBAL: odil_report is static, so whoever links it (apps/odil, in another folder) links FFmpeg
# too and must be able to see the imported target.
pkg_check_modules(ODIL_FFMPEG REQUIRED IMPORTED_TARGET GLOBAL libavformat libavcodec libswscale
                  libavutil)
odil_module(report SOURCES ${ODIL_REPORT_SOURCES}
            DEPS odil::geometry odil::camera odil::servo opencv_core opencv_imgproc
                 opencv_imgcodecs
            PRIVATE_DEPS PkgConfig::ODIL_FFMPEG)
file(GLOB ODIL_REPORT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_REPORT_TESTS AND ODIL_BUILD_TESTS)
  # The tests decode the videos with libavformat themselves, independently of the writer.
  odil_test(report_test SOURCES ${ODIL_REPORT_TESTS} DEPS odil::report PkgConfig::ODIL_FFMPEG
            LABELS report)
  # A sample run report + benchmark index + video, for the headless-browser check.
  add_executable(report_sample ${CMAKE_CURRENT_SOURCE_DIR}/test/report_sample_main.cc)
  target_link_libraries(report_sample PRIVATE odil::report)
  odil_apply_flags(report_sample)
  # Opens the sample in Debian's chromium (scripts/install-deps.sh installs it). Not labelled
  # "unit", so the sanitizer pass (ctest -L unit) leaves it out: it tests the page, not our C++.
  add_test(NAME report.browser_check
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/report/browser_check.sh
                   $<TARGET_FILE:report_sample>)
  set_tests_properties(report.browser_check PROPERTIES LABELS "report;browser" TIMEOUT 300
                                                       SKIP_RETURN_CODE 77)
endif()
