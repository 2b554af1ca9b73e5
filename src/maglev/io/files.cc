#include "maglev/io/files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <system_error>
#include <thread>

namespace maglev::io {

namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kFnvPrime = 1099511628211ULL;

/// The folder of `path` ("." for a bare name).
std::string folderOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

/// What a file of this type is, for messages.
const char* typeName(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

/// The next candidate temporary name of `path`: pid, a process-wide counter and the thread's id
/// (so that two threads or processes never pick the same name), and 6 characters from a
/// generator seeded by both and the clock (O_EXCL makes a clash a retry, never a shared file).
std::string tempCandidate(const std::string& path) {
  static std::atomic<std::uint64_t> counter{0};
  static const char kChars[] = "abcdefghijklmnopqrstuvwxyz0123456789";
  const std::uint64_t n = counter.fetch_add(1);
  std::uint64_t x = static_cast<std::uint64_t>(::getpid()) * 0x9E3779B97F4A7C15ULL ^
                    std::hash<std::thread::id>{}(std::this_thread::get_id()) ^
                    static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
                    (n << 32);
  std::string tail;
  for (int i = 0; i < 6; ++i) {
    x ^= x >> 33, x *= 0xff51afd7ed558ccdULL, x ^= x >> 29;
    tail += kChars[x % (sizeof kChars - 1)];
  }
  return path + ".tmp." + std::to_string(static_cast<long>(::getpid())) + "." + std::to_string(n) + "." +
         tail;
}

/// write(2) of all of `bytes`, through EINTR and short writes; false with errno set on failure.
bool writeAll(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t w = ::write(fd, bytes.data(), bytes.size());
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (w == 0) {
      errno = EIO;
      return false;
    }
    bytes.remove_prefix(static_cast<std::size_t>(w));
  }
  return true;
}

/// An exclusive flock on a folder, held for the object's life (best effort where the file
/// system has no locks).
class FolderLock {
 public:
  explicit FolderLock(const std::string& dir) {
    fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd_ < 0) throw IoError(ioMessage(dir, "cannot open the output folder to lock it", errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      if (errno == ENOLCK || errno == EOPNOTSUPP || errno == EINVAL || errno == EBADF) break;  // no locks
      const int e = errno;
      ::close(fd_);
      throw IoError(ioMessage(dir, "cannot lock the output folder", e));
    }
  }
  ~FolderLock() { ::close(fd_); }  // closing releases the lock
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace

InputError::InputError(std::string file, const std::string& why)
    : std::invalid_argument(file + ": " + why), path(std::move(file)), reason(why) {}

std::string ioMessage(const std::string& path, const std::string& what, int err) {
  return path + ": " + what + ": " + std::strerror(err);
}

// ---- digest ------------------------------------------------------------------------------------

void Digest::add(std::string_view bytes) {
  bytes_ += bytes.size();
  std::size_t i = 0;
  while (tail_n_ != 0 && i < bytes.size()) {  // complete a word begun by an earlier call
    tail_ |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i++])) << (8 * tail_n_);
    if (++tail_n_ == 8) h_ = (h_ ^ tail_) * kFnvPrime, tail_ = 0, tail_n_ = 0;
  }
  for (; i + 8 <= bytes.size(); i += 8) {
    std::uint64_t w = 0;
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(&w, bytes.data() + i, 8);  // one load: the same word as below
    } else {
      for (unsigned k = 0; k < 8; ++k)
        w |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i + k])) << (8 * k);
    }
    h_ = (h_ ^ w) * kFnvPrime;
  }
  for (; i < bytes.size(); ++i)
    tail_ |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * tail_n_++);
}

std::uint64_t Digest::value() const {
  std::uint64_t h = h_;
  if (tail_n_ != 0) h = (h ^ tail_) * kFnvPrime;
  return (h ^ bytes_) * kFnvPrime;
}

std::string Digest::hex() const {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(value()));
  return b;
}

Digest fileDigest(const std::string& path) {
  Digest d;
  readRegularFileBlocks(path, [&](std::string_view block) { d.add(block); });
  return d;
}

// ---- outputs -----------------------------------------------------------------------------------

PendingFile::PendingFile(std::string final_path) : path_(std::move(final_path)) {
  for (int attempt = 0;; ++attempt) {
    tmp_ = tempCandidate(path_);
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ >= 0) return;
    if (errno != EEXIST || attempt > 100) throw IoError(ioMessage(tmp_, "cannot create", errno));
  }
}

PendingFile::~PendingFile() { discard(); }

void PendingFile::write(std::string_view bytes) {
  if (handed_over_) throw IoError(tmp_ + ": cannot write: the file was handed over to a library");
  if (fd_ < 0) throw IoError(tmp_ + ": cannot write: the file is already closed");
  if (!writeAll(fd_, bytes)) throw IoError(ioMessage(tmp_, "cannot write", errno));
  digest_.add(bytes);
}

void PendingFile::finish() {
  if (fd_ < 0) return;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) throw IoError(ioMessage(tmp_, "cannot close", errno));
}

void PendingFile::commit() {
  finish();
  checkOutputTargets({path_});
  if (::rename(tmp_.c_str(), path_.c_str()) != 0)
    throw IoError(ioMessage(path_, "cannot rename " + tmp_ + " to it", errno));
  committed_ = true;
}

const std::string& PendingFile::handOver() {
  finish();
  handed_over_ = true;
  return tmp_;
}

void PendingFile::takeBack() {
  try {
    digest_ = fileDigest(tmp_);
  } catch (const InputError& e) {
    throw IoError(tmp_ + ": cannot read back what was written: " + e.reason);
  }
}

void PendingFile::discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
  committed_ = true;  // nothing left to remove
}

void commitTogether(std::initializer_list<PendingFile*> files, const std::vector<std::string>& obsolete) {
  if (files.size() == 0) return;
  std::vector<std::string> targets;
  for (PendingFile* f : files) {
    f->finish();
    targets.push_back(f->path_);
  }
  checkOutputTargets(targets);
  const FolderLock lock(folderOf(targets.front()));
  PendingFile* marker = *(files.end() - 1);
  // 1. The old marker goes first: from now on no reader pairs it with the files renamed below.
  if (::unlink(marker->path_.c_str()) != 0 && errno != ENOENT)
    throw IoError(ioMessage(marker->path_, "cannot replace", errno));
  for (const std::string& o : obsolete)
    if (::unlink(o.c_str()) != 0 && errno != ENOENT) throw IoError(ioMessage(o, "cannot remove", errno));
  std::vector<std::string> placed;
  auto undo = [&](const std::string& what, PendingFile* f, int err) {
    for (const std::string& p : placed) ::unlink(p.c_str());
    throw IoError(ioMessage(f->path_, what, err) + " (the folder now holds none of this result's files)");
  };
  // 2. The other files, 3. the marker last.
  for (PendingFile* f : files) {
    if (::rename(f->tmp_.c_str(), f->path_.c_str()) != 0) undo("cannot rename " + f->tmp_ + " to it", f, errno);
    f->committed_ = true;
    placed.push_back(f->path_);
  }
}

void writeFileAtomic(const std::string& path, std::string_view content) {
  PendingFile f(path);
  f.write(content);
  f.commit();
}

void createFolder(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir + ": cannot create the folder: " + ec.message());
  if (!fs::is_directory(dir, ec)) throw IoError(dir + ": cannot create the folder: it exists and is not a folder");
}

void checkOutputTargets(const std::vector<std::string>& paths) {
  for (const std::string& p : paths) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0) continue;  // absent (or unreachable: the rename will say)
    if (!S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode))
      throw IoError(p + ": cannot write the result there: it exists and is " + typeName(st.st_mode) +
                    " (remove it or choose another output folder)");
  }
}

// ---- inputs ------------------------------------------------------------------------------------

int openRegularFile(const std::string& path) {
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    throw InputError(path, std::string("cannot read: ") + std::strerror(e));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path, std::string("is ") + typeName(st.st_mode) + ", not a regular file");
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  return fd;
}

void readRegularFileBlocks(const std::string& path, const std::function<void(std::string_view)>& on_block,
                           std::size_t block_bytes) {
  const int fd = openRegularFile(path);
  struct Close {
    int fd;
    ~Close() { ::close(fd); }
  } close_at_end{fd};
  std::vector<char> buf(std::max<std::size_t>(block_bytes, 1));
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path, std::string("read error: ") + std::strerror(errno));
    if (n == 0) return;
    on_block(std::string_view(buf.data(), static_cast<std::size_t>(n)));
  }
}

std::string readRegularFile(const std::string& path) {
  std::string text;
  readRegularFileBlocks(path, [&](std::string_view block) { text.append(block); }, std::size_t{1} << 16);
  return text;
}

bool sameFile(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

void refuseOutputAsInput(const std::string& input, const std::vector<std::string>& outputs) {
  for (const std::string& o : outputs)
    if (sameFile(input, o))
      throw InputError(input, "is also an output of this command (" + o +
                                  "); it would be overwritten while it is read: write the output elsewhere");
}

}  // namespace maglev::io
