#pragma once
// Thin helpers over the HDF5 C++ API for the result and cache files (layout: docs/hdf5.md).
// Files are written under a temporary name and renamed when complete (AtomicH5), so a killed run
// never leaves a truncated file that looks complete.
#include <H5Cpp.h>

#include <string>
#include <vector>

namespace molesim::io::h5 {

H5::Group group(H5::Group& parent, const std::string& name);  // open or create
void write(H5::Group& g, const std::string& name, const std::vector<double>& v);
void write(H5::Group& g, const std::string& name, const std::vector<int>& v);
void write2d(H5::Group& g, const std::string& name, const std::vector<double>& v, std::size_t rows, std::size_t cols);
// (n, 3) rows (a[i], b[i], 0): planar points or vectors as the 3-vectors readers such as ParaView's Xdmf3
// readers take straight from the file (io/xdmf.hpp).  a and b must have the same length.
void write_xy0(H5::Group& g, const std::string& name, const std::vector<double>& a, const std::vector<double>& b);
// (n, 3) rows (a, b, c); c empty: (a, b, 0) as write_xy0
void write_xyz(H5::Group& g, const std::string& name, const std::vector<double>& a, const std::vector<double>& b,
               const std::vector<double>& c);
void attr(H5::H5Object& o, const std::string& name, const std::string& v);
void attr(H5::H5Object& o, const std::string& name, double v);
std::vector<double> read(const H5::Group& g, const std::string& name);
std::vector<int> read_int(const H5::Group& g, const std::string& name);
std::string attr_str(const H5::H5Object& o, const std::string& name);
double attr_double(const H5::H5Object& o, const std::string& name);
bool has(const H5::Group& g, const std::string& name);

class AtomicH5 {
 public:
  explicit AtomicH5(std::string path);  // creates path + ".tmp-<pid>"
  H5::H5File& file() { return file_; }
  H5::Group root() { return file_.openGroup("/"); }
  void commit();                        // close and rename into place
  ~AtomicH5();                          // removes the temporary if not committed
 private:
  std::string path_, tmp_;
  H5::H5File file_;
  bool done_ = false;
};

// Write a text file atomically (temporary + rename).
void write_text_atomic(const std::string& path, const std::string& text);
// Remove the temporaries ("<name>.tmp-<pid>") that killed processes left in `dir`.
void remove_stale_temporaries(const std::string& dir);

}  // namespace molesim::io::h5
