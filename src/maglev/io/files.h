#pragma once
/// Files in and out, the one place that decides how maglev touches the file system
/// (docs/reliability.md, "No half-written results"):
///
///  - every output is written to a temporary file of its own in the target's folder
///    (NAME.tmp.<pid>.<n>.<6 random characters>, created with mkstemp, so no two writers, processes
///    or threads, ever share one) and renamed over NAME only when it is complete;
///  - files that belong together (timeseries.csv and metrics.json of one run; results.csv and
///    sweep.json of a sweep) are committed as a set: under an exclusive lock on the folder, the
///    set's marker (its last file) is removed first and renamed into place last, so a folder that
///    holds the marker holds the whole set of one commit, and a failure between the renames
///    leaves none of the set rather than a mix of two runs;
///  - every write, close and rename is checked, and its error names the file and the system's
///    reason (errno);
///  - inputs must be regular files (a directory, FIFO or device is refused before it is read, so
///    a FIFO never blocks) and must not be one of the command's outputs.

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace maglev::io {

/// An output could not be created, written, closed or renamed (exit status 1); what() names the
/// file, what failed and the reason: "out/metrics.json: cannot write: No space left on device".
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// An input that cannot be used: missing, unreadable, not a regular file, or one of the outputs
/// (exit status 2); what() is "FILE: reason" (the file is also in `path`).
struct InputError : std::invalid_argument {
  InputError(std::string file, const std::string& reason);
  std::string path;
  std::string reason;  ///< what() without the "FILE: " prefix
};

/// "PATH: WHAT: strerror(err)".
std::string ioMessage(const std::string& path, const std::string& what, int err);

/// The digest of a file's bytes recorded beside it (metrics.json's run.timeseries, sweep.json's
/// results): FNV-1a 64 over its little-endian 64-bit words (the last one zero-padded), then the
/// byte count mixed in the same way. Cheap (one multiply per 8 bytes), not cryptographic: it tells
/// a file from another run's, not from a forgery.
class Digest {
 public:
  void add(std::string_view bytes);
  std::uint64_t bytes() const { return bytes_; }
  /// The digest of everything added (the object can take more afterwards).
  std::uint64_t value() const;
  /// value() as 16 lower-case hex digits.
  std::string hex() const;

 private:
  std::uint64_t h_ = 14695981039346656037ULL, bytes_ = 0, tail_ = 0;
  unsigned tail_n_ = 0;  ///< bytes in tail_ (< 8)
};

/// Bytes and digest of the file at `path`; throws InputError if it cannot be read.
Digest fileDigest(const std::string& path);

/// An output file being written: a fresh temporary file beside `final_path`, written through,
/// then renamed over it by commit() or commitTogether(). The destructor removes the temporary
/// file unless it was committed. Throws IoError.
class PendingFile {
 public:
  explicit PendingFile(std::string final_path);
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  /// Appends bytes (all of them, or IoError with errno's reason).
  void write(std::string_view bytes);
  /// Closes the file (idempotent); IoError if the close fails.
  void finish();
  /// finish(), then renames over the final path (a single file, no set).
  void commit();
  /// Removes the temporary file (idempotent; also done by the destructor).
  void discard();

  /// For a library that writes a file by its name (HDF5 for timeseries.h5, matio for .mat):
  /// closes this object's descriptor and returns the temporary file's name (it exists, empty,
  /// created with O_EXCL, so the name is this writer's alone); the library opens it by that name
  /// (truncating), writes and closes it. write() is then refused.
  const std::string& handOver();
  /// After the library has closed the file: takes the size and digest from its bytes on disk
  /// (IoError if it cannot be read), so that commit() and commitTogether() treat it as if it
  /// had been written through write().
  void takeBack();

  const std::string& path() const { return path_; }
  const std::string& tempPath() const { return tmp_; }
  const Digest& digest() const { return digest_; }

 private:
  friend void commitTogether(std::initializer_list<PendingFile*> files, const std::vector<std::string>& obsolete);
  std::string path_, tmp_;
  int fd_ = -1;
  bool committed_ = false, handed_over_ = false;
  Digest digest_;
};

/// Commits `files` (all in one folder) as one set, the last one its marker: finishes each, then,
/// holding an exclusive flock on the folder (so concurrent maglev writers commit one at a time),
/// removes the old marker, renames the others into place, and renames the marker last. On any
/// failure the files of the set already renamed are removed again (the folder then holds none of
/// the set, never a mix of two commits) and IoError is thrown. Without flock support on the file
/// system (ENOLCK, EOPNOTSUPP) the order alone is kept. `obsolete` names files of the folder
/// that belonged to the set's previous commit and have no place in this one (a run's series in
/// the other output.format): they are removed under the lock, after the old marker.
void commitTogether(std::initializer_list<PendingFile*> files, const std::vector<std::string>& obsolete = {});

/// Writes `content` to `path` through a PendingFile (temporary name, then rename).
void writeFileAtomic(const std::string& path, std::string_view content);

/// Creates `dir` and its parents if needed; IoError ("cannot create folder: Not a directory").
void createFolder(const std::string& dir);

/// IoError if an output target exists and is not a regular file (a directory named metrics.json,
/// a FIFO): checked before a long run starts, so that it fails at once, not at the end.
void checkOutputTargets(const std::vector<std::string>& paths);

/// The whole content of the regular file `path`. InputError: "cannot open: No such file or
/// directory", "is a directory, not a file", "is a FIFO, not a regular file", a read error. The
/// file is opened without blocking and checked with fstat before anything is read.
std::string readRegularFile(const std::string& path);

/// An open file descriptor of the regular file `path`, checked as readRegularFile does (the
/// caller closes it).
int openRegularFile(const std::string& path);

/// Reads the regular file `path` (checked as readRegularFile) `block_bytes` at a time, handing
/// each block to `on_block`; InputError on a read error (or what on_block throws).
void readRegularFileBlocks(const std::string& path, const std::function<void(std::string_view)>& on_block,
                           std::size_t block_bytes = std::size_t{1} << 20);

/// InputError "is also an output of this command (OUTPUT)" if `input` is the same file (device
/// and inode, so through links too) as an existing one of `outputs`.
void refuseOutputAsInput(const std::string& input, const std::vector<std::string>& outputs);

/// True if `a` and `b` exist and are the same file or folder.
bool sameFile(const std::string& a, const std::string& b);

}  // namespace maglev::io
