// A plain main() for the fuzz harnesses (tests/fuzz/CMakeLists.txt): feeds every file named on
// the command line, and every file under every folder named, to LLVMFuzzerTestOneInput once, in
// sorted order. A harness reports a finding by aborting, so a clean exit means that no input of
// the committed corpus or of the findings regressed. Used by the ctest tests fuzz.replay.<target>
// in the builds that have no libFuzzer (GCC, and the ASan + UBSan unit-test build).

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> InputsUnder(const fs::path& path) {
  std::vector<fs::path> inputs;
  if (fs::is_directory(path)) {
    for (const fs::directory_entry& entry : fs::recursive_directory_iterator(path)) {
      if (entry.is_regular_file()) inputs.push_back(entry.path());
    }
  } else if (fs::is_regular_file(path)) {
    inputs.push_back(path);
  }
  std::sort(inputs.begin(), inputs.end());
  return inputs;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s FILE_OR_FOLDER...\n", argv[0]);
    return 2;
  }
  int replayed = 0;
  for (int i = 1; i < argc; ++i) {
    const std::vector<fs::path> inputs = InputsUnder(argv[i]);
    if (inputs.empty() && !fs::is_directory(argv[i])) {
      std::fprintf(stderr, "%s: no such file or folder\n", argv[i]);
      return 2;
    }
    for (const fs::path& input : inputs) {
      std::ifstream in(input, std::ios::binary);
      std::ostringstream buffer;
      buffer << in.rdbuf();
      const std::string bytes = buffer.str();
      std::printf("replay %s (%zu bytes)\n", input.c_str(), bytes.size());
      std::fflush(stdout);  // The last line names the input if the harness aborts.
      LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      ++replayed;
    }
  }
  std::printf("replayed %d inputs, no finding\n", replayed);
  return 0;
}
