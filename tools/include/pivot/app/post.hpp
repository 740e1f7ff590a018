#pragma once
// `pivot post` as a function, so that tests drive what the CLI does; the
// postprocessor itself is pivot::post (post/include/pivot/post/post.hpp).

#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>

#include "pivot/post/post.hpp"

namespace pivot::app {

struct PostRequest {
  std::filesystem::path cl;
  std::string machine;                           // path or name (resolve_machine)
  std::optional<std::filesystem::path> output;   // empty: the program goes to `out`
  std::optional<std::filesystem::path> offsets;  // G54 X Y Z of this file = the pivot
  post::PostOptions options;
};

/// What `pivot post` does. Exit codes: 0 ok, 1 input error (CL, YAML,
/// offsets, unsupported machine, unreachable point), 2 usage (unknown
/// machine name).
int post_command(const PostRequest& request, std::ostream& out, std::ostream& err);

}  // namespace pivot::app
