#include "io/xdmf.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <vector>

#include "io/h5.hpp"

namespace molesim::io {

namespace {

struct Snap {
  std::string path;  // HDF5 path of the snapshot group
  double t = 0.0;
  hsize_t n = 0, m = 0;  // discs, outline points
};

struct Series {
  std::string name;
  std::vector<Snap> snaps;
};

hsize_t length(const H5::Group& g, const std::string& name) {
  if (!g.nameExists(name)) return 0;
  return static_cast<hsize_t>(g.openDataSet(name).getSpace().getSimpleExtentNpoints());
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

void scan(const H5::Group& g, const std::string& path, std::vector<Series>& out) {
  for (hsize_t k = 0; k < g.getNumObjs(); ++k) {
    const std::string name = g.getObjnameByIdx(k);
    if (g.childObjType(name) != H5O_TYPE_GROUP) continue;
    const H5::Group child = g.openGroup(name);
    const std::string cpath = path + "/" + name;
    if (name != "snapshots") {
      scan(child, cpath, out);
      continue;
    }
    Series s;
    s.name = path.empty() ? "" : path.substr(1);
    for (hsize_t j = 0; j < child.getNumObjs(); ++j) {
      const std::string sn = child.getObjnameByIdx(j);
      if (!all_digits(sn) || child.childObjType(sn) != H5O_TYPE_GROUP) continue;
      const H5::Group one = child.openGroup(sn);
      Snap p;
      p.path = cpath + "/" + sn;
      p.t = one.attrExists("t") ? h5::attr_double(one, "t") : 0.0;
      p.n = length(one, "x");
      p.m = length(one, "outline_x");
      // described only with the (n, 3) copies and the vertex cells (write_snapshots): a file written
      // before them has nothing every reader can show
      if (p.m != 0 && length(one, "outline_xyz") != 3 * p.m) p.m = 0;
      if (p.n > 0 && length(one, "xyz") == 3 * p.n && length(one, "vxyz") == 3 * p.n && length(one, "vertex_cells") == p.n)
        s.snaps.push_back(p);
    }
    std::sort(s.snaps.begin(), s.snaps.end(), [](const Snap& a, const Snap& b) { return a.t < b.t; });
    if (!s.snaps.empty()) out.push_back(std::move(s));
  }
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// Plain HDF DataItems only, read as they are by all three XDMF readers of ParaView 5.11: the legacy
// "XDMF Reader" (Xdmf 2) and Xdmf3ReaderS / Xdmf3ReaderT (Xdmf 3; File > Open picks Xdmf3ReaderS).
// Earlier versions built (x, y, 0) with ItemType="Function" JOIN($0, $1, 0 * $0) from the stored
// columns: the Xdmf3 readers skip such items ("Skipping unrecognized array type") and show 0 points,
// and they read no X_Y_Z geometry from HDF5 either, so the snapshots now hold (n, 3) copies (xyz, vxyz,
// outline_xyz).  The Xdmf3 readers also make no cells for a topology without connectivity (points
// but 0 cells, which the Points and Surface representations do not draw), so each snapshot holds its
// vertex cells 0..n-1 (vertex_cells); the outline's few indices are written inline.
class Writer {
 public:
  explicit Writer(std::string file) : file_(std::move(file)) {}
  std::string item(const std::string& path, const std::string& dims, bool is_int = false) const {
    return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + (is_int ? "Int\" Precision=\"4" : "Float\" Precision=\"8") +
           "\" Format=\"HDF\">" + file_ + ":" + path + "</DataItem>";
  }
  std::string item(const std::string& path, hsize_t n, bool is_int = false) const { return item(path, std::to_string(n), is_int); }
  std::string rows3(const std::string& path, hsize_t n) const { return item(path, std::to_string(n) + " 3"); }
  // connectivity 0, 1, ..., k - 1 of one cell, inline (k is an outline's point count: tens)
  static std::string inline_cell(hsize_t k) {
    std::string v;
    for (hsize_t i = 0; i < k; ++i) {
      if (i > 0) v += ' ';
      v += std::to_string(i);
    }
    return "<DataItem Dimensions=\"1 " + std::to_string(k) + "\" NumberType=\"Int\" Precision=\"4\" Format=\"XML\">" + v + "</DataItem>";
  }
 private:
  std::string file_;
};

}  // namespace

int write_xdmf(const std::string& h5_path, const std::string& xmf_path) {
  std::vector<Series> series;
  std::string command;
  {
    H5::H5File f(h5_path, H5F_ACC_RDONLY);
    const H5::Group root = f.openGroup("/");
    if (root.attrExists("command")) command = h5::attr_str(root, "command");
    scan(root, "", series);
  }
  if (series.empty()) return 0;
  const Writer w(std::filesystem::path(h5_path).filename().string());
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<!-- molesim bed snapshots of " << std::filesystem::path(h5_path).filename().string()
    << " (io/xdmf.hpp); open with ParaView's File > Open (any of its XDMF readers) -->\n"
    << "<Xdmf Version=\"2.0\">\n<Domain>\n";
  for (const Series& s : series) {
    const std::string name = s.name.empty() ? (command.empty() ? "run" : command) : s.name;
    x << "<Grid Name=\"" << name << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const Snap& p : s.snaps) {
      x << " <Grid Name=\"" << name << " t=" << num(p.t) << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
        << "  <Time Value=\"" << num(p.t) << "\"/>\n"
        << "  <Grid Name=\"discs\" GridType=\"Uniform\">\n"
        << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << p.n << "\" NodesPerElement=\"1\">"
        << w.item(p.path + "/vertex_cells", p.n, true) << "</Topology>\n"
        << "   <Geometry GeometryType=\"XYZ\">" << w.rows3(p.path + "/xyz", p.n) << "</Geometry>\n"
        << "   <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">" << w.item(p.path + "/r", p.n) << "</Attribute>\n"
        << "   <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">" << w.rows3(p.path + "/vxyz", p.n) << "</Attribute>\n"
        << "   <Attribute Name=\"contact_force\" AttributeType=\"Scalar\" Center=\"Node\">" << w.item(p.path + "/force", p.n)
        << "</Attribute>\n"
        << "   <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">" << w.item(p.path + "/id", p.n, true) << "</Attribute>\n"
        << "  </Grid>\n";
      if (p.m >= 4)  // a closed outline: m points, the last repeats the first
        x << "  <Grid Name=\"penetrator\" GridType=\"Uniform\">\n"
          << "   <Topology TopologyType=\"Polygon\" NumberOfElements=\"1\" NodesPerElement=\"" << p.m - 1 << "\">"
          << Writer::inline_cell(p.m - 1) << "</Topology>\n"
          << "   <Geometry GeometryType=\"XYZ\">" << w.rows3(p.path + "/outline_xyz", p.m) << "</Geometry>\n"
          << "  </Grid>\n";
      x << " </Grid>\n";
    }
    x << "</Grid>\n";
  }
  x << "</Domain>\n</Xdmf>\n";
  h5::write_text_atomic(xmf_path, x.str());
  return static_cast<int>(series.size());
}

}  // namespace molesim::io
