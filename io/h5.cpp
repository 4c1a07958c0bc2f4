#include "io/h5.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace molesim::io::h5 {

H5::Group group(H5::Group& parent, const std::string& name) {
  if (parent.nameExists(name)) return parent.openGroup(name);
  return parent.createGroup(name);
}

void write(H5::Group& g, const std::string& name, const std::vector<double>& v) {
  hsize_t dims[1] = {v.size()};
  H5::DataSpace sp(1, dims);
  H5::DataSet ds = g.createDataSet(name, H5::PredType::NATIVE_DOUBLE, sp);
  if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_DOUBLE);
}

void write(H5::Group& g, const std::string& name, const std::vector<int>& v) {
  hsize_t dims[1] = {v.size()};
  H5::DataSpace sp(1, dims);
  H5::DataSet ds = g.createDataSet(name, H5::PredType::NATIVE_INT, sp);
  if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_INT);
}

void write2d(H5::Group& g, const std::string& name, const std::vector<double>& v, std::size_t rows, std::size_t cols) {
  if (v.size() != rows * cols) throw std::logic_error("write2d: size mismatch for " + name);
  hsize_t dims[2] = {rows, cols};
  H5::DataSpace sp(2, dims);
  H5::DataSet ds = g.createDataSet(name, H5::PredType::NATIVE_DOUBLE, sp);
  if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_DOUBLE);
}

void write_xy0(H5::Group& g, const std::string& name, const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::logic_error("write_xy0: size mismatch for " + name);
  std::vector<double> v(3 * a.size(), 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    v[3 * i] = a[i];
    v[3 * i + 1] = b[i];
  }
  write2d(g, name, v, a.size(), 3);
}

void write_xyz(H5::Group& g, const std::string& name, const std::vector<double>& a, const std::vector<double>& b,
               const std::vector<double>& c) {
  if (c.empty()) return write_xy0(g, name, a, b);
  if (a.size() != b.size() || a.size() != c.size()) throw std::logic_error("write_xyz: size mismatch for " + name);
  std::vector<double> v(3 * a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    v[3 * i] = a[i];
    v[3 * i + 1] = b[i];
    v[3 * i + 2] = c[i];
  }
  write2d(g, name, v, a.size(), 3);
}

void attr(H5::H5Object& o, const std::string& name, const std::string& v) {
  H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
  H5::Attribute a = o.createAttribute(name, st, H5::DataSpace(H5S_SCALAR));
  a.write(st, v);
}

void attr(H5::H5Object& o, const std::string& name, double v) {
  H5::Attribute a = o.createAttribute(name, H5::PredType::NATIVE_DOUBLE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_DOUBLE, &v);
}

std::vector<double> read(const H5::Group& g, const std::string& name) {
  H5::DataSet ds = g.openDataSet(name);
  const hssize_t n = ds.getSpace().getSimpleExtentNpoints();
  std::vector<double> v(static_cast<std::size_t>(n));
  if (n > 0) ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
  return v;
}

std::vector<int> read_int(const H5::Group& g, const std::string& name) {
  H5::DataSet ds = g.openDataSet(name);
  const hssize_t n = ds.getSpace().getSimpleExtentNpoints();
  std::vector<int> v(static_cast<std::size_t>(n));
  if (n > 0) ds.read(v.data(), H5::PredType::NATIVE_INT);
  return v;
}

std::string attr_str(const H5::H5Object& o, const std::string& name) {
  H5::Attribute a = o.openAttribute(name);
  H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
  std::string s;
  a.read(st, s);
  return s;
}

double attr_double(const H5::H5Object& o, const std::string& name) {
  H5::Attribute a = o.openAttribute(name);
  double v = 0.0;
  a.read(H5::PredType::NATIVE_DOUBLE, &v);
  return v;
}

bool has(const H5::Group& g, const std::string& name) { return g.nameExists(name); }

AtomicH5::AtomicH5(std::string path)
    : path_(std::move(path)), tmp_(path_ + ".tmp-" + std::to_string(::getpid())),
      file_(tmp_, H5F_ACC_TRUNC) {}

void AtomicH5::commit() {
  // flush first: H5File::close() only closes the file once the caller's groups and datasets are
  // closed too (HDF5's default weak close degree), so without it the rename could come before the
  // metadata reach the disk, and a kill in between leaves an unreadable file under the final name
  file_.flush(H5F_SCOPE_GLOBAL);
  file_.close();
  std::filesystem::rename(tmp_, path_);
  done_ = true;
}

AtomicH5::~AtomicH5() {
  if (!done_) {
    try { file_.close(); } catch (...) {}
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  bool ok = false;
  {
    std::ofstream out(tmp, std::ios::binary);
    if (out) {
      out << text;
      out.flush();
      ok = static_cast<bool>(out);
    }
  }
  if (!ok) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot write '" + tmp + "'");
  }
  std::filesystem::rename(tmp, path);
}

void remove_stale_temporaries(const std::string& dir) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const auto at = name.rfind(".tmp-");
    if (at == std::string::npos || at + 5 >= name.size()) continue;
    const std::string pid = name.substr(at + 5);
    if (pid.find_first_not_of("0123456789") != std::string::npos || pid.size() > 9) continue;
    const pid_t p = static_cast<pid_t>(std::stol(pid));
    if (p == ::getpid() || (::kill(p, 0) == 0 || errno == EPERM)) continue;  // its writer is alive
    std::error_code ec2;
    std::filesystem::remove(e.path(), ec2);
  }
}

}  // namespace molesim::io::h5
