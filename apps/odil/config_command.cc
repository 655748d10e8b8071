// odil config show: the effective configuration (docs/config.md), complete, as YAML. With no
// file it prints the defaults, which is the documented way to start a config of one's own:
//   odil config show > my.yaml    # edit, then: odil run --config my.yaml ...

#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include "commands.h"
#include "odil/config/output_dir.h"
#include "odil/trial/trial_config.h"

namespace odil::app {

CLI::Option* AddConfigOption(CLI::App& cmd, std::string* path) {
  return cmd.add_option("--config", *path,
                        "YAML configuration (docs/config.md; `odil config show` prints the "
                        "defaults); absent keys keep their defaults");
}

trial::TrialOptions LoadConfigOrDefaults(const std::string& path) {
  return path.empty() ? trial::DefaultTrialConfig() : trial::LoadTrialConfig(path);
}

void WriteConfigYaml(const config::OutputDir& out, const trial::TrialOptions& options) {
  const std::string path = out.Path("config.yaml");
  std::ofstream file(path);
  file << trial::DumpTrialConfig(options);
  file.close();
  if (!file) throw std::runtime_error(path + ": cannot write (permissions or disk space?)");
}

void RegisterConfigCommand(CLI::App& app) {
  CLI::App* config = app.add_subcommand("config", "The YAML configuration (docs/config.md)");
  config->require_subcommand(1);
  auto path = std::make_shared<std::string>();
  CLI::App* show = config->add_subcommand(
      "show", "Print the effective configuration (the defaults, or FILE on top of them)");
  AddConfigOption(*show, path.get());
  show->callback([path] {
    // Loaded first, so that a bad file is refused (one line naming the key) before any output.
    const std::string yaml = trial::DumpTrialConfig(LoadConfigOrDefaults(*path));
    std::fputs(yaml.c_str(), stdout);
  });
}

}  // namespace odil::app
