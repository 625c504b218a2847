#pragma once
// The scale-out forms of `wmrlab batch` (docs/scale-out.md), kept apart from batch_command.cc:
//   wmrlab batch SPEC --shard i/N --db FILE [--workers N] [--quiet]
//       the members whose index = i (mod N) into their own store file, resumable
//       (server/research/batch_shard.h); exit 0 when every member of the shard is stored whole
//       (a diverged member is a result), 1 when some are not (cancelled: SIGINT or SIGTERM, as
//       scancel sends), 2 bad input
//   wmrlab batch SPEC --executor slurm [--shards N] [--partition P] [--time T]
//       [--sbatch-arg ARG]... [--workers N] [--work-dir DIR] [--db FILE | --data-dir D] [--wait]
//       an sbatch array of N shards and a merge job into the store
//       (server/research/slurm_executor.h); with --wait, exit 1 when a shard or the merge failed,
//       naming the shard's task id and log

#include <optional>
#include <ostream>
#include <span>
#include <string>

namespace wmrlab {

// nullopt when `args` use neither --shard nor --executor: plain `wmrlab batch` then.
std::optional<int> ScaleOutBatchCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

}  // namespace wmrlab
