// The output folder of a sweep: refused, replaced or resumed by the same rules for the CLI and
// Python; members.csv cut at its last complete row on resume; summary.json from the rows.
#include "io/sweep_folder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/sweep_file.h"
#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class SweepFolderTest : public testing::TempDirTest {
 protected:
  // A sweep of `count` members on scenarios/test-short.yaml (0.5 s flights).
  SweepPlan plan(int count, int seed = 7) {
    const std::string text = fmt::format(
        "base: {}/scenarios/test-short.yaml\ncount: {}\nseed: {}\nfactors:\n"
        "  payload.mass: {{uniform: [1.8, 2.2]}}\n", COTRANS_SOURCE_DIR, count, seed);
    SweepPlan p;
    const auto err = load_sweep_string(text, "s.yaml", ".", {}, p);
    EXPECT_FALSE(err) << err->to_string();
    return p;
  }
  // Members `members` of p written to dir as a sweep would, then its summary.
  void write_rows(const SweepPlan& p, const fs::path& dir, std::initializer_list<long> members) {
    fs::create_directories(dir);
    MembersFile f;
    std::string err;
    ASSERT_TRUE(f.open(dir / "members.csv", 0, members_csv_header(p), &err)) << err;
    for (long k : members) ASSERT_TRUE(f.write(format_member_row(p, run_member(p, k))));
    f.close();
    ASSERT_FALSE(write_sweep_summary(p, dir, {"test", dir.string(), 0.0, 0, 1, false}));
  }
};

TEST_F(SweepFolderTest, GivenAFolderWithRows_WhenPreparedFresh_ThenItIsRefusedNamingTheChoices) {
  // GIVEN a folder a sweep has written
  const SweepPlan p = plan(3);
  SweepFolder f;
  ASSERT_FALSE(prepare_sweep_folder(p, dir_ / "o", FolderMode::kFresh, &f));
  EXPECT_TRUE(fs::is_directory(dir_ / "o"));
  EXPECT_EQ(f.keep_bytes, 0u);
  write_rows(p, dir_ / "o", {0});
  // WHEN it is prepared as a new one THEN it is refused, in the caller's spelling, untouched
  const auto cli = prepare_sweep_folder(p, dir_ / "o", FolderMode::kFresh, &f);
  ASSERT_TRUE(cli);
  EXPECT_THAT(*cli, HasSubstr("--resume"));
  EXPECT_THAT(*cli, HasSubstr("--force"));
  const auto py = prepare_sweep_folder(p, dir_ / "o", FolderMode::kFresh, &f, {"resume=True", "force=True", "out="});
  ASSERT_TRUE(py);
  EXPECT_THAT(*py, HasSubstr("resume=True"));
  EXPECT_TRUE(fs::exists(dir_ / "o/members.csv"));
  // AND replacing it empties it
  ASSERT_FALSE(prepare_sweep_folder(p, dir_ / "o", FolderMode::kReplace, &f));
  EXPECT_TRUE(fs::is_empty(dir_ / "o"));
}

TEST_F(SweepFolderTest, GivenATornLastRow_WhenResumed_ThenCompleteRowsAreKeptAndTheTornOneCut) {
  // GIVEN two complete rows and half of a third (a sweep killed while writing)
  const SweepPlan p = plan(4);
  write_rows(p, dir_ / "o", {2, 0});
  const std::string whole = testing::slurp(dir_ / "o/members.csv");
  const std::string third = format_member_row(p, run_member(p, 1));
  testing::write_file(dir_ / "o/members.csv", whole + third.substr(0, third.size() / 2));
  // WHEN resumed
  SweepFolder f;
  ASSERT_FALSE(prepare_sweep_folder(p, dir_ / "o", FolderMode::kResume, &f));
  // THEN the members done are the complete rows' and the bytes kept end at the last of them
  EXPECT_EQ(f.done, (std::set<long>{0, 2}));
  EXPECT_EQ(f.keep_bytes, whole.size());
  // AND reopening for appending cuts the torn line, so the next row starts on its own line
  MembersFile m;
  std::string err;
  ASSERT_TRUE(m.open(dir_ / "o/members.csv", f.keep_bytes, members_csv_header(p), &err)) << err;
  ASSERT_TRUE(m.write(third));
  m.close();
  EXPECT_EQ(testing::slurp(dir_ / "o/members.csv"), whole + third);
}

TEST_F(SweepFolderTest, GivenAFolderOfAnotherSweep_WhenResumed_ThenItIsRefusedByFingerprint) {
  // GIVEN a folder written by a sweep with another seed (same columns)
  write_rows(plan(3, 7), dir_ / "o", {0});
  // WHEN resumed by this sweep THEN it is refused, naming the folder
  SweepFolder f;
  const auto err = prepare_sweep_folder(plan(3, 8), dir_ / "o", FolderMode::kResume, &f);
  ASSERT_TRUE(err);
  EXPECT_THAT(*err, HasSubstr("different sweep file"));
  EXPECT_THAT(*err, HasSubstr((dir_ / "o").string()));
  EXPECT_TRUE(f.done.empty());
}

TEST_F(SweepFolderTest, GivenRows_WhenTheSummaryIsWritten_ThenItCountsThem) {
  // GIVEN two rows of a three-member sweep
  const SweepPlan p = plan(3);
  write_rows(p, dir_ / "o", {0, 1});
  // WHEN its summary is written THEN it holds the two members, incomplete
  nlohmann::ordered_json s;
  ASSERT_FALSE(write_sweep_summary(p, dir_ / "o", {"test", "o", 1.0, 2, 1, false}, &s));
  EXPECT_EQ(s["counts"]["done"], 2);
  EXPECT_EQ(s["complete"], false);
  EXPECT_EQ(nlohmann::json::parse(testing::slurp(dir_ / "o/summary.json"))["counts"]["done"], 2);
  // AND a folder without members.csv gives an error naming the file, not an empty summary
  const auto err = write_sweep_summary(p, dir_ / "nowhere", {"test", "o", 1.0, 0, 1, false});
  ASSERT_TRUE(err);
  EXPECT_THAT(*err, HasSubstr("members.csv"));
}

}  // namespace
}  // namespace cotrans::io
