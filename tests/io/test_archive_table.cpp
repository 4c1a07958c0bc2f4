// Archive::table (io/checkpoint.hpp): a checkpoint's strokes stored as one dataset per member.  The
// table must give back every value bit for bit (a resumed run continues from them), read the group per
// element that checkpoints of format 4 hold, and refuse a member it cannot store as a column.
#include <catch2/catch.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
#include "io/h5.hpp"

namespace fs = std::filesystem;
using molesim::io::Archive;

namespace {

struct Row {
  double x = 0.0;
  long steps = 0;
  int k = 0;
  std::size_t n = 0;
  bool flag = false;
};

template <class A>
void row_fields(A& e, Row& r) {
  e("x", r.x);
  e("steps", r.steps);
  e("k", r.k);
  e("n", r.n);
  e("flag", r.flag);
}

std::vector<Row> rows() {
  // values a double column must not round: -0, NaN, a subnormal, the largest finite; 64-bit integers
  return {{-0.0, 9007199254740993L, -7, 1u << 31, true},
          {std::numeric_limits<double>::quiet_NaN(), -1L, 0, 0, false},
          {std::numeric_limits<double>::denorm_min(), 0L, 2147483647, 18446744073709551615ull >> 1, true},
          {std::numeric_limits<double>::max(), 123456789012345L, -2147483647, 42, false}};
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_rows(const std::vector<Row>& got, const std::vector<Row>& want) {
  REQUIRE(got.size() == want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    CHECK(same_bits(got[i].x, want[i].x));
    CHECK(got[i].steps == want[i].steps);
    CHECK(got[i].k == want[i].k);
    CHECK(got[i].n == want[i].n);
    CHECK(got[i].flag == want[i].flag);
  }
}

struct TempFile {
  std::string path;
  TempFile() {
    path = (fs::temp_directory_path() / ("molesim_table_" + std::to_string(::getpid()) + ".h5")).string();
  }
  ~TempFile() { fs::remove(path); }
};

}  // namespace

TEST_CASE("Archive table: rows round-trip bit for bit as one dataset per member", "[io][sanitize]") {
  TempFile t;
  std::vector<Row> v = rows();
  {
    H5::H5File f(t.path, H5F_ACC_TRUNC);
    Archive a(f.openGroup("/"), true);
    a.table("rows", v, [](auto& e, Row& r) { row_fields(e, r); });
  }
  H5::H5File f(t.path, H5F_ACC_RDONLY);
  H5::Group g = f.openGroup("/rows");
  CHECK_FALSE(g.nameExists("0"));               // no group per element
  CHECK(g.getNumObjs() == 5);                    // one dataset per member
  CHECK(molesim::io::h5::read(g, "x").size() == v.size());
  std::vector<Row> back;
  Archive r(f.openGroup("/"), false);
  back.resize(1);  // loading replaces what was there
  r.table("rows", back, [](auto& e, Row& row) { row_fields(e, row); });
  check_rows(back, v);
}

TEST_CASE("Archive table: reads the group-per-element layout of checkpoint format 4", "[io][sanitize]") {
  TempFile t;
  std::vector<Row> v = rows();
  {
    H5::H5File f(t.path, H5F_ACC_TRUNC);
    Archive a(f.openGroup("/"), true);
    a.list("rows", v, [](auto& e, Row& r) { row_fields(e, r); });
  }
  H5::H5File f(t.path, H5F_ACC_RDONLY);
  CHECK(f.openGroup("/rows").nameExists("0"));
  std::vector<Row> back;
  Archive r(f.openGroup("/"), false);
  r.table("rows", back, [](auto& e, Row& row) { row_fields(e, row); });
  check_rows(back, v);
}

TEST_CASE("Archive table: an empty table, a member that is not a scalar, a short column", "[io][sanitize]") {
  TempFile t;
  H5::Exception::dontPrint();
  {
    H5::H5File f(t.path, H5F_ACC_TRUNC);
    Archive a(f.openGroup("/"), true);
    std::vector<Row> none;
    a.table("empty", none, [](auto& e, Row& r) { row_fields(e, r); });
    std::vector<Row> one(1);
    std::vector<double> arr{1.0};
    CHECK_THROWS_AS(a.table("bad", one, [&](auto& e, Row&) { e("arr", arr); }), std::logic_error);
    std::string s = "x";
    CHECK_THROWS_AS(a.table("bad_s", one, [&](auto& e, Row&) { e("s", s); }), std::logic_error);
    // a table whose count says 3 rows over columns of 2
    std::vector<Row> two(2);
    a.table("short", two, [](auto& e, Row& r) { row_fields(e, r); });
  }
  {
    H5::H5File f(t.path, H5F_ACC_RDWR);
    H5::Group g = f.openGroup("/short");
    g.removeAttr("count");
    const std::int64_t three = 3;  // the count as Archive writes a std::size_t: a 64-bit integer attribute
    g.createAttribute("count", H5::PredType::NATIVE_INT64, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_INT64, &three);
  }
  H5::H5File f(t.path, H5F_ACC_RDONLY);
  Archive r(f.openGroup("/"), false);
  std::vector<Row> back(2);
  r.table("empty", back, [](auto& e, Row& row) { row_fields(e, row); });
  CHECK(back.empty());
  CHECK_THROWS_WITH(r.table("short", back, [](auto& e, Row& row) { row_fields(e, row); }),
                    Catch::Contains("column 'x' has 2 rows, row 2 asked"));
}
