// AtomicH5 (io/h5.hpp): the file that appears under the final name must already be complete.  A
// checkpoint is read by `molesim resume` after a SIGKILL that can land at any instant, so the bytes
// on disk at the rename are all a reader will ever get.  The CI once failed exactly so: the
// checkpoint's root group was still open at commit(), HDF5's default (weak) close kept the file
// open, the rename came before the metadata reached the disk, and a kill in that window left a
// checkpoint that could not be opened.
#include <catch2/catch.hpp>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "io/h5.hpp"

namespace fs = std::filesystem;
namespace h5 = molesim::io::h5;

TEST_CASE("AtomicH5: the renamed file is complete while the writer still holds its groups", "[io][sanitize]") {
  const fs::path dir = fs::temp_directory_path() / ("molesim_atomic_h5_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "a.h5").string(), copy = (dir / "copy.h5").string();
  std::vector<double> v(5000);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = 0.5 * static_cast<double>(i);
  {
    h5::AtomicH5 f(path);
    H5::Group root = f.root();  // held across commit(), as the checkpoint writer holds its Archive
    H5::Group g = h5::group(root, "state");
    h5::write(g, "x", v);
    h5::attr(root, "kind", std::string("state"));
    f.commit();
    REQUIRE(fs::exists(path));
    // a reader that comes now (a kill here, then `molesim resume`) sees only what is on disk
    fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
  }
  H5::Exception::dontPrint();
  H5::H5File r(copy, H5F_ACC_RDONLY);
  H5::Group root = r.openGroup("/");
  CHECK(h5::attr_str(root, "kind") == "state");
  CHECK(h5::read(r.openGroup("state"), "x") == v);
  r.close();
  std::error_code ec;
  fs::remove_all(dir, ec);
}
