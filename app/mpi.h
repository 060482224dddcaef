#pragma once
// Distribution over the ranks of an MPI job (`mpirun -np N adaptune tune|map ...`, a build with
// -DADAPTUNE_WITH_MPI=ON). Rank 0 runs the subcommand: the algorithm, the outputs, the
// progress. Every other rank parses the same command line, builds the same problem, and then
// serves work items until rank 0 ends the job: rank 0 hands the items of a batch (a
// generation's individuals, a map's cells) out one at a time to whichever rank is free
// (dynamic load balancing) and puts the results back in the order of the items. A result
// depends only on its item, never on the rank that computed it, so the files are the same bit
// for bit for every number of ranks and threads. Without MPI (or with one rank) everything
// runs in the one process, as before.
#include <functional>
#include <string>
#include <vector>

#include "adaptune/src/remote_batch.h"

namespace adaptune::cli::mpi {

/// Whether this build has MPI.
bool Built();
/// Whether MPI was initialised (a distributing subcommand of an MPI build).
bool Initialised();
/// This process's rank and the number of ranks (0 and 1 without MPI or outside mpirun).
int Rank();
int Size();
/// A rank other than 0 of a job of several: it serves, it writes nothing.
inline bool IsWorker() { return Size() > 1 && Rank() != 0; }
/// Rank 0 of a job of several: it hands items out.
inline bool IsDistributing() { return Size() > 1 && Rank() == 0; }

/// On rank 0 of a job of several, a RemoteBatch that hands the items to the other ranks; empty
/// (run locally) otherwise.
RemoteBatch Distributor();

/// On a worker: evaluates each item it is sent with `run` until rank 0 ends the job, then
/// returns 0 (the subcommand's exit code). An exception from `run` ends the job (MPI_Abort)
/// with its message.
int Serve(const std::function<std::string(const std::string& item)>& run);

/// Initialises MPI (when built with it) for main's lifetime; at the end, rank 0 ends the
/// workers' Serve loops, and a worker whose subcommand failed aborts the job.
class Session {
 public:
  /// `distributed`: the subcommand distributes its work; only then is MPI initialised (other
  /// subcommands, and a build without MPI, only read the launcher's rank and size from the
  /// environment, so that main can refuse them under mpirun). A worker's stderr is silenced:
  /// rank 0 reports what every rank would.
  Session(int* argc, char*** argv, bool distributed);
  ~Session();
  /// The subcommand's exit code, for the end of the job.
  void SetExitCode(int code) { exit_code_ = code; }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

 private:
  int exit_code_ = 0;
};

}  // namespace adaptune::cli::mpi
