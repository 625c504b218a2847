#pragma once
// A fresh directory under the system temp dir, removed with the object: for store files and
// static-file roots in the server tests.

#include <filesystem>
#include <random>
#include <string>
#include <system_error>

namespace wmrlab::testing {

class ScratchDirectory {
 public:
  explicit ScratchDirectory(const std::string& label = "wmrlab_server_test") {
    std::random_device random;
    path_ = std::filesystem::temp_directory_path() /
            (label + "_" + std::to_string(random()) + "_" + std::to_string(random()));
    std::filesystem::create_directories(path_);
  }
  ~ScratchDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

}  // namespace wmrlab::testing
