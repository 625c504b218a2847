#include "server/cli/sample_files.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "server/common/csv_cell.h"
#include "server/common/json_output.h"
#include "server/scenarios/json_file.h"

namespace wmrlab {

std::size_t FormatShortest(double value, char* buffer) {
  if (std::isnan(value)) {
    std::memcpy(buffer, "nan", 3);
    return 3;
  }
  if (std::isinf(value)) {
    const char* text = value > 0 ? "inf" : "-inf";
    const std::size_t length = std::strlen(text);
    std::memcpy(buffer, text, length);
    return length;
  }
  // std::to_chars without a precision gives the shortest text that parses back to `value`.
  const auto result = std::to_chars(buffer, buffer + kMaxNumberChars, value);
  return static_cast<std::size_t>(result.ptr - buffer);
}

bool SampleFileFormatOf(const std::filesystem::path& path, SampleFileFormat& format) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".csv") format = SampleFileFormat::kCsv;
  else if (extension == ".json") format = SampleFileFormat::kJson;
  else return false;
  return true;
}

SampleFileWriter::SampleFileWriter(const std::filesystem::path& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw InputError(path.string() + ": cannot write: " + std::strerror(errno));
  // A large buffer: one fwrite per sample row would otherwise be a syscall per few rows.
  std::setvbuf(file_, nullptr, _IOFBF, std::size_t{1} << 20);
}

SampleFileWriter::~SampleFileWriter() {
  if (file_) std::fclose(file_);
}

void SampleFileWriter::Write(const char* data, std::size_t size) {
  if (!file_ || !error_.empty()) return;
  if (std::fwrite(data, 1, size, file_) != size) error_ = path_.string() + ": write failed: " + std::strerror(errno);
}

void SampleFileWriter::Close() {
  if (!file_) return;
  const bool flush_failed = std::fflush(file_) != 0 || std::ferror(file_);
  const int saved_errno = errno;
  const bool close_failed = std::fclose(file_) != 0;
  file_ = nullptr;
  if (error_.empty() && (flush_failed || close_failed))
    error_ = path_.string() + ": write failed: " + std::strerror(flush_failed ? saved_errno : errno);
}

namespace {

std::string JsonString(const std::string& text) {
  return nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

void CsvSampleWriter::OnStart(const ChannelLayout& layout) {
  prepend_time_ = layout.IndexOf("t") < 0;
  width_ = layout.names.size();
  std::string header = prepend_time_ ? "t" : "";
  for (const auto& name : layout.names) {
    if (!header.empty()) header += ',';
    header += CsvTextCell(name);
  }
  header += '\n';
  Write(header);
  line_.resize((width_ + 1) * (kMaxNumberChars + 1) + 1);
}

void CsvSampleWriter::OnSample(const Sample& sample) {
  char* out = line_.data();
  if (prepend_time_) out += FormatShortest(sample.t, out);
  for (std::size_t i = 0; i < width_; ++i) {
    if (i > 0 || prepend_time_) *out++ = ',';
    // A sample shorter than its layout would misalign every later column: pad with nan.
    out += FormatShortest(i < sample.values.size() ? sample.values[i] : std::nan(""), out);
  }
  *out++ = '\n';
  Write(line_.data(), static_cast<std::size_t>(out - line_.data()));
}

void CsvSampleWriter::OnFinish(const RunOutcome& outcome) {
  (void)outcome;
  Close();
}

void JsonSampleWriter::OnStart(const ChannelLayout& layout) {
  prepend_time_ = layout.IndexOf("t") < 0;
  names_.clear();
  if (prepend_time_) names_.push_back("t");
  names_.insert(names_.end(), layout.names.begin(), layout.names.end());
  columns_.assign(names_.size(), {});
}

void JsonSampleWriter::OnSample(const Sample& sample) {
  std::size_t column = 0;
  if (prepend_time_) columns_[column++].push_back(sample.t);
  for (std::size_t i = 0; column < columns_.size(); ++i, ++column)
    columns_[column].push_back(i < sample.values.size() ? sample.values[i] : std::nan(""));
}

void JsonSampleWriter::OnFinish(const RunOutcome& outcome) {
  (void)outcome;
  std::string text = "{\"channels\":[";
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (i) text += ',';
    text += JsonString(names_[i]);
  }
  text += "],\"data\":{";
  Write(text);
  char number[kMaxNumberChars];
  for (std::size_t c = 0; c < names_.size(); ++c) {
    if (c) Write(",", 1);
    Write(JsonString(names_[c]));
    Write(":[", 2);
    for (std::size_t r = 0; r < columns_[c].size(); ++r) {
      if (r) Write(",", 1);
      const double value = columns_[c][r];
      if (std::isfinite(value)) Write(number, FormatShortest(value, number));
      else Write(JsonString(std::string(NonFiniteText(value))));
    }
    Write("]", 1);
  }
  Write("}}\n", 3);
  columns_.clear();
  Close();
}

std::unique_ptr<SampleFileWriter> MakeSampleFileWriter(const std::filesystem::path& path) {
  SampleFileFormat format;
  if (!SampleFileFormatOf(path, format))
    throw InputError(path.string() + ": the samples file must end in .csv or .json");
  if (format == SampleFileFormat::kCsv) return std::make_unique<CsvSampleWriter>(path);
  return std::make_unique<JsonSampleWriter>(path);
}

}  // namespace wmrlab
