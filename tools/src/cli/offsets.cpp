// `pivot offsets show|set --machine M --offsets F [records...]`: show or
// change an offsets file (atomic save; a record changes only what it names).
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "pivot/app/run.hpp"
#include "pivot/app/store_lock.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/offsets/store.hpp"

namespace pivot::cli {
namespace {

struct OffsetsCli {
  std::string machine, file;
  std::vector<std::string> records;
};

int offsets_command(const OffsetsCli& c, bool show) {
  std::filesystem::path mp = app::resolve_machine(c.machine, ".");
  if (mp.empty()) {
    std::cerr << "error: machine '" << c.machine << "' not found\n";
    return kUsage;
  }
  machines::LoadResult lr = machines::load(mp);
  if (!lr.config) {
    print(std::cerr, lr.diagnostics);
    return kInputError;
  }
  std::vector<offsets::FileLock> locks;  // load -> set -> save is one step
  if (!app::lock_stores({c.file}, locks, std::cerr)) return kInputError;
  offsets::Store store = interp::make_store(lr.config->nominal);
  std::vector<Diagnostic> diags;
  std::error_code ec;
  if (std::filesystem::exists(c.file, ec) && !store.load(c.file, diags)) {
    print(std::cerr, diags);
    return kInputError;
  }
  if (!c.records.empty()) {
    // Each argument is one record; all are checked before anything is saved.
    for (size_t k = 0; k < c.records.size(); ++k)
      if (!store.apply_record(c.records[k], "<command line>", static_cast<int>(k + 1), diags)) {
        print(std::cerr, diags);
        return kInputError;
      }
    if (!store.save(c.file, diags)) {
      print(std::cerr, diags);
      return kInputError;
    }
  }
  if (show || c.records.empty()) {
    std::string text;
    if (!store.to_text(text, c.file, diags)) {
      print(std::cerr, diags);
      return kInputError;
    }
    std::cout << text;
  }
  return kOk;
}

}  // namespace

void add_offsets(CLI::App& app, int& exit_code) {
  auto c = std::make_shared<OffsetsCli>();
  CLI::App* off = app.add_subcommand("offsets", "show or set work/tool offsets and macro variables of an offsets file");
  off->require_subcommand(1);
  CLI::App* show = off->add_subcommand("show", "print the offsets file (normalised)");
  CLI::App* set = off->add_subcommand("set", "set records, e.g. 'work G54 X=-300 Y=-200' 'tool 1 hg=50' 'var 500 1.5'");
  for (CLI::App* s : {show, set}) {
    s->add_option("--machine,-m", c->machine, "machine YAML file or name")->required();
    s->add_option("--offsets", c->file, "offsets file")->required();
  }
  set->add_option("records", c->records, "records in the offsets file format")->required();
  show->callback([c, &exit_code] { exit_code = offsets_command(*c, true); });
  set->callback([c, &exit_code] { exit_code = offsets_command(*c, false); });
}

}  // namespace pivot::cli
