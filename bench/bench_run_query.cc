// The run table's query (server/research/run_query.h) over 10,000 stored runs seeded directly
// (tests/server/research/seed_runs.h): the page of 50 a filter selects, with its total count,
// for a few filters; median and p99 in ms over the repetitions, then one JSON line.
//   bench_run_query [runs=10000] [repetitions=30]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/research/run_query.h"
#include "tests/server/research/seed_runs.h"
#include "tests/server/scratch_directory.h"

namespace {

using namespace wmrlab;

struct Figure {
  std::string label;
  double median_ms = 0, p99_ms = 0;
  std::int64_t total = 0;
};

Figure Measure(Store& store, const std::string& label, const RunListRequest& request, int repetitions) {
  std::vector<double> ms;
  std::int64_t total = 0;
  for (int i = 0; i < repetitions; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const RunListPage page = ListRunsByQuery(store, request);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    total = page.total;
  }
  std::sort(ms.begin(), ms.end());
  const std::size_t p99 = std::min(ms.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(ms.size())));
  return {label, ms[ms.size() / 2], ms[p99], total};
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 10000;
  const int repetitions = argc > 2 ? std::atoi(argv[2]) : 30;
  testing::ScratchDirectory dir("wmrlab_bench_run_query");
  Store store((dir / "runs.db").string());
  const auto seed_start = std::chrono::steady_clock::now();
  testing::SeedRuns(store, runs);
  std::printf("seeded %d runs in %.0f ms\n", runs,
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - seed_start).count());

  std::vector<Figure> figures;
  auto page = [](std::string filter) {
    RunListRequest request;
    request.filter = std::move(filter);
    request.limit = 50;
    return request;
  };
  figures.push_back(Measure(store, "newest 50, no filter", page(""), repetitions));
  figures.push_back(Measure(store, "tag = thesis", page("tag = thesis"), repetitions));
  figures.push_back(Measure(
      store, "controller = rmpc and metrics.errors.position_error.rms < 0.05 and tag = thesis",
      page("controller = rmpc and metrics.errors.position_error.rms < 0.05 and tag = thesis"), repetitions));
  RunListRequest sorted = page("metrics.errors.position_error.rms < 0.05");
  sorted.sort = "/errors/position_error/rms";
  sorted.ascending = true;
  sorted.metrics = {"/errors/position_error/rms", "/errors/position_error/e_max", "params.controller.params.k1"};
  figures.push_back(Measure(store, "rms < 0.05, sorted by rms, 3 metric columns", sorted, repetitions));
  RunListRequest deep = page("");
  deep.offset = runs - 50;
  deep.sort = "name";
  figures.push_back(Measure(store, "sorted by name, last page", deep, repetitions));

  nlohmann::json out = {{"runs", runs}, {"repetitions", repetitions}, {"queries", nlohmann::json::array()}};
  for (const Figure& f : figures) {
    std::printf("%-75s total %6lld  median %7.2f ms  p99 %7.2f ms\n", f.label.c_str(), static_cast<long long>(f.total),
                f.median_ms, f.p99_ms);
    out["queries"].push_back({{"query", f.label}, {"total", f.total}, {"median_ms", f.median_ms}, {"p99_ms", f.p99_ms}});
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
