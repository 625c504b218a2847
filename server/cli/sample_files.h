#pragma once
// Sample files a run writes on request (`wmrlab run --samples FILE`):
//   CSV:  a header row of the layout's channel names, then one row per sample; numbers in the
//         shortest form that reads back to the same double; nan, inf, -inf spelled so.
//   JSON: columnar, {"channels": [names...], "data": {name: [values...], ...}}; a value that is
//         not finite is written as null (JSON has no NaN).
// The CSV writer streams rows as samples arrive, so a long run holds nothing in memory; the
// columnar JSON writer has to keep the columns until the run ends.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/sink.h"

namespace wmrlab {

// Shortest round-trip decimal of `value` into `buffer` (kMaxNumberChars long); returns the
// length. Non-finite values give "nan", "inf", "-inf".
inline constexpr std::size_t kMaxNumberChars = 32;  // a double needs at most 24
std::size_t FormatShortest(double value, char* buffer);

enum class SampleFileFormat { kCsv, kJson };

// From the file name's extension (.csv or .json, any case); false when it is neither.
bool SampleFileFormatOf(const std::filesystem::path& path, SampleFileFormat& format);

// A sink writing one file. Opening happens at construction (throws InputError), so a bad path
// is reported before a run starts; write errors are collected and reported by error() after
// OnFinish.
class SampleFileWriter : public SampleSink {
 public:
  ~SampleFileWriter() override;
  // "" when everything was written.
  const std::string& error() const { return error_; }

 protected:
  explicit SampleFileWriter(const std::filesystem::path& path);
  void Write(const char* data, std::size_t size);
  void Write(const std::string& text) { Write(text.data(), text.size()); }
  void Close();

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  std::string error_;
};

class CsvSampleWriter final : public SampleFileWriter {
 public:
  explicit CsvSampleWriter(const std::filesystem::path& path) : SampleFileWriter(path) {}
  void OnStart(const ChannelLayout& layout) override;
  void OnSample(const Sample& sample) override;
  void OnFinish(const RunOutcome& outcome) override;

 private:
  bool prepend_time_ = false;  // the layout has no "t": write Sample::t as the first column
  std::size_t width_ = 0;
  std::vector<char> line_;  // one row, sized at OnStart so OnSample never allocates
};

// Columnar JSON cannot be written row by row, so the columns are kept until OnFinish.
class JsonSampleWriter final : public SampleFileWriter {
 public:
  explicit JsonSampleWriter(const std::filesystem::path& path) : SampleFileWriter(path) {}
  void OnStart(const ChannelLayout& layout) override;
  void OnSample(const Sample& sample) override;
  void OnFinish(const RunOutcome& outcome) override;

 private:
  bool prepend_time_ = false;
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
};

// The writer for `path`'s format; throws InputError for an unknown extension or an unopenable file.
std::unique_ptr<SampleFileWriter> MakeSampleFileWriter(const std::filesystem::path& path);

}  // namespace wmrlab
