// Program flow, file search: the default ProgramLibrary. Looks for the files
// a Fanuc-style program store would hold, folder by folder.

#include <cstdio>
#include <filesystem>
#include <system_error>

#include "pivot/interp/devices.hpp"

namespace pivot::interp {

std::optional<std::string> FileProgramLibrary::find(long number) {
  char digits[24];
  std::snprintf(digits, sizeof digits, "%04ld", number);
  const std::string o4 = std::string("O") + digits;
  const std::string plain = std::to_string(number);
  const std::string o = "O" + plain;
  for (const std::string& d : folders_) {
    const std::filesystem::path dir = d.empty() ? std::filesystem::path(".") : std::filesystem::path(d);
    for (const std::string& name : {o4 + ".nc", o4 + ".NC", o4, o + ".nc", plain + ".nc"}) {
      const std::filesystem::path f = dir / name;
      std::error_code ec;
      if (std::filesystem::is_regular_file(f, ec)) return f.string();
    }
  }
  return std::nullopt;
}

}  // namespace pivot::interp
