#pragma once
#include <string>

#include "adaptune/src/config.h"
#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/json_reader.h"
#include "adaptune/tuner/ga.h"

namespace adaptune::tuner {

class Tuning;

/// A double as JSON that reads back bit for bit: a number when finite (nlohmann writes
/// round-trip digits), otherwise the string "inf", "-inf" or "nan" (JSON has no such numbers).
Json ExactNumber(double v);
/// @throws ConfigError naming `path` if `j` is neither a number nor one of those strings.
double ReadExactNumber(const Json& j, const std::string& path);

Json ToJson(const FitnessValue& f);
Json ToJson(const Individual& ind);
Json ToJson(const GenerationLog& g);

/// The GA state as JSON (everything but elapsed_s, which is timing and kept apart).
Json StateToJson(const GaState& s);
/// Reads the JSON types of a state strictly: every key present, no unknown key, integers as
/// JSON integers in range (checked before any cast), genes as finite numbers. It does not know
/// the problem: ReadCheckpoint checks lengths, bounds and the counters' consistency.
/// @throws ConfigError naming the element of a malformed state (path below `path`).
GaState StateFromJson(const Json& j, const std::string& path = "checkpoint.state");

/// The checkpoint's format tag. Version 3 added `version` and `git_commit`, the writer's;
/// version 2 added `checksum`, `state.seed` and made `timing` required. Earlier files are
/// refused (version 1 cannot be verified, version 2 does not say which program wrote it).
inline constexpr const char* kCheckpointFormat = "adaptune-tune-checkpoint-3";

/// The adaptune that wrote a checkpoint (adaptune --version): a run resumed from it is computed
/// by two invocations, and its result says by which.
struct CheckpointWriter {
  std::string version, git_commit;
  /// Empty when this program's commit wrote it, else a warning that says it did not.
  std::string OtherCommitWarning() const;
};
/// `cp` with this program's `version` and `git_commit`.
void StampWriter(Json* cp);
/// The writer of `cp`, whose keys `version` and `git_commit` must be strings (named in errors
/// as `prefix` + key). A checkpoint of another version is refused: same seed, same result holds
/// for one program, and another version may compute differently. One of this version from
/// another commit (a development build) is returned: the caller warns and records it.
/// @throws ConfigError naming the key.
CheckpointWriter ReadWriter(const Json& cp, const std::string& prefix);
/// {"version": ..., "git_commit": ...}.
Json ToJson(const CheckpointWriter& w);

/// "fnv1a64:" and 16 lowercase hex digits: FNV-1a 64 over the bytes of `cp.dump()` (compact,
/// keys sorted, nlohmann's round-trip number digits) with the `checksum` key removed. So it
/// covers every other field (timing included) and any reformatting of the file that leaves
/// the values alone keeps it valid.
std::string CheckpointChecksum(const Json& cp);
/// `cp` with its `checksum` set.
Json SealCheckpoint(Json cp);

/// A checkpoint that passed every check of ReadCheckpoint: what `tune --resume` continues.
struct ResumePoint {
  Json config;  // the resolved config of the run that wrote it
  ControllerKind kind;
  GaState state;  // elapsed_s from `timing`
  CheckpointWriter writer;
};

/// Reads the text of a checkpoint and refuses anything but an undamaged one written by this
/// format: valid JSON, the format tag, the checksum, then (independently of the checksum, which
/// anyone can recompute) every field: JSON types; the config parses and builds the tuning it
/// describes (controller tunable, algorithm ga or ga+cobyla and equal to the config's);
/// `state.seed` equal to `tuner.seed` and `log[0].best` a point of that seed's initial
/// population; population size; every gene vector's length, finiteness and bounds; J finite or
/// "inf", violation >= 0 or "inf", extras of the problem's length; generation <=
/// tuner.max_generations; evaluations = population + generation * children; stall counters
/// consistent with the log and its limit; the log one entry per generation, its last entry the
/// best of the population with its feasible fraction; stall_reference the best of the
/// generation of the last reset; the RNG state a well-formed mt19937_64 state; timing.elapsed_s
/// finite and >= 0. `file` names the file in messages.
/// @throws ConfigError (path: the field's dotted path; message: "<file>: <field> ...") and
/// nothing else for any input.
ResumePoint ReadCheckpoint(const std::string& text, const std::string& file);

/// The checks between a checkpoint's state and the tuning that resumes it (its config with the
/// stopping rules that --resume may change): the same population and genes, and limits that
/// the state has not passed (tuner.max_generations >= state.generation, the GA's evaluation
/// budget >= state.evaluations).
/// @throws ConfigError naming `file` and the field.
void CheckResumable(const GaState& s, const Tuning& resumed, const std::string& file);

}  // namespace adaptune::tuner
