// Writing a file so that a crash never leaves half of it: the bytes go to a temporary file
// beside the target (unique to this process and call), are fsync'd, renamed over the target,
// and the folder is fsync'd, so the target is always either the old file or the whole new one.
#pragma once

#include <filesystem>
#include <string_view>

namespace onav {

// Writes `bytes` to `path` atomically. With `create_folders`, missing parent folders are made
// first. Throws onav::Error "<path>: cannot write (<reason>)" (or "cannot create the folder")
// and leaves no temporary file behind.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                           bool create_folders = false);

}  // namespace onav
