# camera::ReadPngSize / ReadRgbPng / ReadDepthPng / ReadMaskPng (src/camera/image_io.cc) and
# their writers, for the round trip.
odil_fuzz_target(fuzz_image_readers
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_image_readers.cc
  DEPS odil::camera)
