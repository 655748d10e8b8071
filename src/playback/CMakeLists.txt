# playback: recording what a controller saw and did through the hardware interfaces, and a
# Robot / RgbdCamera pair that serve a recording offline (docs/playback.md).
odil_module(playback SOURCES recording.cc playback.cc
            DEPS odil::robot odil::camera odil::config nlohmann_json::nlohmann_json
                 opencv_core opencv_imgcodecs)
odil_test(playback_test SOURCES test/playback_test.cc DEPS odil::playback)
