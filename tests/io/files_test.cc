// io/files.h, the one mechanism every output and input goes through (issue 16): temporary names
// unique per process and thread, sets committed together (the marker last, none of the set after
// a failure), errors that name the file and errno's reason, the digest, and the input checks
// (regular files only, never one of the outputs).

#include "maglev/io/files.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <memory>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using namespace maglev;
using maglev::test::slurp;
using maglev::test::TempDir;

TEST(PendingFile, TemporaryNamesAreUniqueAcrossThreads) {
  const TempDir tmp;
  const std::string target = (tmp.path() / "timeseries.csv").string();
  std::mutex mu;
  std::set<std::string> names;
  std::vector<std::thread> pool;
  for (int t = 0; t < 8; ++t)
    pool.emplace_back([&] {
      std::vector<std::unique_ptr<io::PendingFile>> open;  // all open at once
      for (int k = 0; k < 50; ++k) open.push_back(std::make_unique<io::PendingFile>(target));
      std::lock_guard<std::mutex> lock(mu);
      for (const auto& f : open) {
        EXPECT_EQ(f->tempPath().rfind(target + ".tmp." + std::to_string(::getpid()) + ".", 0), 0u) << f->tempPath();
        names.insert(f->tempPath());
      }
    });
  for (auto& th : pool) th.join();
  EXPECT_EQ(names.size(), 400u);
  EXPECT_TRUE(maglev::test::tempFiles(tmp.path()).empty()) << "the destructors remove them";
}

TEST(PendingFile, CommitReplacesTheTargetAndDiscardLeavesIt) {
  const TempDir tmp;
  const std::string target = (tmp.path() / "a.txt").string();
  io::writeFileAtomic(target, "old");
  {
    io::PendingFile f(target);
    f.write("new, unfinished");
  }  // destroyed without a commit
  EXPECT_EQ(slurp(target), "old");
  io::writeFileAtomic(target, "new");
  EXPECT_EQ(slurp(target), "new");
  EXPECT_EQ(tmp.entries(), std::vector<std::string>{"a.txt"});
}

/// A folder with an old pair and a new pair written under temporary names, not yet committed.
struct TwoPairs {
  TempDir tmp;
  std::string ts = (tmp.path() / "timeseries.csv").string(), mj = (tmp.path() / "metrics.json").string();
  std::unique_ptr<io::PendingFile> a, b;
  TwoPairs() {
    io::writeFileAtomic(ts, "old series");
    io::writeFileAtomic(mj, "old metrics");
    a = std::make_unique<io::PendingFile>(ts);
    b = std::make_unique<io::PendingFile>(mj);
    a->write("new series");
    b->write("new metrics");
  }
};

TEST(CommitTogether, TheSetReplacesTheOldSetMarkerLast) {
  TwoPairs p;
  const TempDir& tmp = p.tmp;
  const std::string &ts = p.ts, &mj = p.mj;
  io::commitTogether({p.a.get(), p.b.get()});
  EXPECT_EQ(slurp(ts), "new series");
  EXPECT_EQ(slurp(mj), "new metrics");
  EXPECT_EQ(tmp.entries(), (std::vector<std::string>{"metrics.json", "timeseries.csv"}));
}

TEST(CommitTogether, AFailureBetweenTheRenamesLeavesNoneOfTheSet) {
  TwoPairs p;
  const TempDir& tmp = p.tmp;
  // The marker's temporary file vanishes (as if removed by someone): its rename fails after the
  // series was renamed. The folder must not hold the new series beside the old metrics.
  p.b->finish();
  fs::remove(p.b->tempPath());
  try {
    io::commitTogether({p.a.get(), p.b.get()});
    ADD_FAILURE() << "committed";
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.json: cannot rename"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("the folder now holds none of this result's files"), std::string::npos);
  }
  EXPECT_TRUE(tmp.entries().empty()) << tmp.entries().size();
}

TEST(CommitTogether, ATargetThatIsADirectoryFailsBeforeAnythingChanges) {
  const TempDir tmp;
  const std::string ts = (tmp.path() / "timeseries.csv").string(), mj = (tmp.path() / "metrics.json").string();
  io::writeFileAtomic(ts, "old series");
  fs::create_directory(mj);
  io::PendingFile a(ts), b(mj);
  a.write("new series");
  b.write("new metrics");
  EXPECT_THROW(io::commitTogether({&a, &b}), io::IoError);
  EXPECT_EQ(slurp(ts), "old series");
  EXPECT_THROW(io::checkOutputTargets({mj}), io::IoError);
}

TEST(PendingFile, WriteErrorsNameTheFileAndTheReason) {
  try {
    io::writeFileAtomic("/nonexistent-dir-maglev/x.json", "{}");
    ADD_FAILURE();
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir-maglev/x.json.tmp."), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot create: No such file or directory"), std::string::npos) << e.what();
  }
  try {
    io::createFolder("/proc/maglev-cannot-be-here");
    ADD_FAILURE();
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/maglev-cannot-be-here: cannot create the folder"), std::string::npos);
  }
}

TEST(Digest, IsFnv1aOverLittleEndianWordsThenTheLength) {
  auto reference = [](const std::string& bytes) {
    std::uint64_t h = 14695981039346656037ULL;
    std::string padded = bytes;
    while (padded.size() % 8) padded += '\0';
    for (std::size_t i = 0; i < padded.size(); i += 8) {
      std::uint64_t w = 0;
      for (int k = 0; k < 8; ++k) w |= std::uint64_t{static_cast<unsigned char>(padded[i + k])} << (8 * k);
      h = (h ^ w) * 1099511628211ULL;
    }
    return (h ^ bytes.size()) * 1099511628211ULL;
  };
  std::string text;
  for (int i = 0; i < 1000; ++i) text += static_cast<char>(i * 37 + 11);
  for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 63u, 1000u}) {
    const std::string part = text.substr(0, n);
    io::Digest one;
    one.add(part);
    EXPECT_EQ(one.value(), reference(part)) << n;
    // Any split into pieces gives the same digest.
    io::Digest pieces;
    for (std::size_t i = 0; i < part.size(); i += 3) pieces.add(std::string_view(part).substr(i, 3));
    EXPECT_EQ(pieces.value(), one.value()) << n;
    EXPECT_EQ(pieces.bytes(), n);
  }
  io::Digest a, b;
  a.add("kp = 5000");
  b.add("kp = 7000");
  EXPECT_NE(a.hex(), b.hex());
  EXPECT_EQ(a.hex().size(), 16u);
}

TEST(Inputs, OnlyRegularFilesAreRead) {
  const TempDir tmp;
  const fs::path fifo = tmp.path() / "f", dir = tmp.path() / "d", file = tmp.path() / "x.toml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  fs::create_directory(dir);
  std::ofstream(file) << "name = \"x\"\n";
  EXPECT_EQ(io::readRegularFile(file.string()), "name = \"x\"\n");
  auto reason = [](const fs::path& p) {
    try {
      io::readRegularFile(p.string());
    } catch (const io::InputError& e) {
      EXPECT_EQ(std::string(e.what()), p.string() + ": " + e.reason);
      return e.reason;
    }
    return std::string("read");
  };
  EXPECT_EQ(reason(fifo), "is a FIFO, not a regular file");  // and it did not block
  EXPECT_EQ(reason(dir), "is a directory, not a regular file");
  EXPECT_EQ(reason(tmp.path() / "missing"), "cannot open: No such file or directory");
  EXPECT_EQ(reason("/dev/null"), "is a character device, not a regular file");
}

TEST(Inputs, AnInputThatIsAnOutputIsRefusedThroughLinks) {
  const TempDir tmp;
  const fs::path out = tmp.path() / "results.csv", link = tmp.path() / "link.csv", hard = tmp.path() / "hard.csv";
  std::ofstream(out) << "x";
  fs::create_symlink(out, link);
  fs::create_hard_link(out, hard);
  for (const fs::path& in : {out, link, hard})
    EXPECT_THROW(io::refuseOutputAsInput(in.string(), {(tmp.path() / "sweep.json").string(), out.string()}),
                 io::InputError)
        << in;
  std::ofstream(tmp.path() / "other.csv") << "x";
  EXPECT_NO_THROW(io::refuseOutputAsInput((tmp.path() / "other.csv").string(), {out.string()}));
  EXPECT_NO_THROW(io::refuseOutputAsInput((tmp.path() / "missing").string(), {out.string()}));
}

}  // namespace
