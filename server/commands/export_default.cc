// `posecast export-default OUT.glb`: writes the embedded default character as binary glTF.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include "anim/default_rig/default_character.h"
#include "protocol/crypto.h"
#include "server/commands/commands.h"

namespace posecast::cli {

bool WriteDefaultCharacter(std::string_view path_view) {
  const std::string path(path_view);
  const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
  // Write next to the target and rename, so a failed write never leaves a truncated file.
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    std::fprintf(stderr, "posecast: cannot write %s: %s\n", tmp.c_str(), std::strerror(errno));
    return false;
  }
  const bool written = std::fwrite(glb.data(), 1, glb.size(), f) == glb.size();
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) {
    std::fprintf(stderr, "posecast: cannot write %s: %s\n", tmp.c_str(), std::strerror(errno));
    std::remove(tmp.c_str());
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::fprintf(stderr, "posecast: cannot rename %s to %s: %s\n", tmp.c_str(), path.c_str(),
                 ec.message().c_str());
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

void AddExportDefault(CommandLine& cl, CLI::App& parent) {
  auto path = std::make_shared<std::string>();
  CLI::App& cmd =
      cl.Add(parent, "export-default", "writes the embedded default character as binary glTF",
             Usage{"posecast export-default", "usage: posecast export-default OUT.glb"}, [path] {
               if (!WriteDefaultCharacter(*path)) return 1;
               const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
               std::fprintf(stderr, "wrote %s (%zu bytes, sha256 %s)\n", path->c_str(), glb.size(),
                            protocol::HexString(protocol::Sha256(glb)).c_str());
               return 0;
             });
  cmd.add_option("OUT.glb", *path, "the file to write (replaced atomically)")
      ->required()
      ->type_name("")
      ->check([](const std::string& v) {
        return v.empty() || v.front() == '-' ? "expected a file name, got '" + v + "'"
                                             : std::string();
      });
}

}  // namespace posecast::cli
