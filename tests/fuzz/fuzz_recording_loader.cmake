# playback::LoadRecording and LoadFrame (recording.cc, also the Recorder that writes the default
# frames), and the PlaybackRobot / PlaybackCamera that serve a loaded recording (playback.cc).
odil_fuzz_target(fuzz_recording_loader
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_recording_loader.cc
          ${PROJECT_SOURCE_DIR}/src/playback/recording.cc
          ${PROJECT_SOURCE_DIR}/src/playback/playback.cc
  DEPS odil::camera odil::robot odil::config odil::geometry nlohmann_json::nlohmann_json
       opencv_core opencv_imgcodecs)
