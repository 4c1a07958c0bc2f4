#include "io/checkpoint.hpp"

#include <filesystem>
#include <stdexcept>

#include "io/fields.hpp"
#include "io/h5.hpp"
#include "scenarios/scenario.hpp"

namespace fs = std::filesystem;

namespace molesim::io {
using namespace molesim::scenarios;

namespace {

// The HDF5 library is not necessarily built thread safe; sub-runs of a study may checkpoint from
// concurrent threads, so every checkpoint file operation is serialised.
std::mutex& h5_mutex() {
  static std::mutex m;
  return m;
}

constexpr int kFormat = 5;  // layout version of the checkpoint files (3: StrokeRecord::scoop_load; 4: the arm's re-press, the rest criterion at the stroke's end; 5: the strokes as a table)
constexpr int kOldestReadable = 4;  // format 4 differs only in the strokes' layout, which Archive::table reads too

template <class T>
void write_vec(H5::Group& g, const std::string& name, const std::vector<T>& v, const H5::PredType& t) {
  hsize_t dims[1] = {v.size()};
  H5::DataSpace sp(1, dims);
  H5::DataSet ds = g.createDataSet(name, t, sp);
  if (!v.empty()) ds.write(v.data(), t);
}

template <class T>
void read_vec(const H5::Group& g, const std::string& name, std::vector<T>& v, const H5::PredType& t) {
  H5::DataSet ds = g.openDataSet(name);
  const hssize_t n = ds.getSpace().getSimpleExtentNpoints();
  v.assign(static_cast<std::size_t>(n), T{});
  if (n > 0) ds.read(v.data(), t);
}

void attr_i64(H5::Group& g, const std::string& name, std::int64_t v) {
  H5::Attribute a = g.createAttribute(name, H5::PredType::NATIVE_INT64, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_INT64, &v);
}
std::int64_t read_i64(const H5::Group& g, const std::string& name) {
  std::int64_t v = 0;
  g.openAttribute(name).read(H5::PredType::NATIVE_INT64, &v);
  return v;
}

}  // namespace

Archive Archive::sub(const std::string& name) {
  return Archive(saving_ ? g_.createGroup(name) : g_.openGroup(name), saving_);
}

// A table's cell (row_) of column `name`: saving appends the row, loading reads the column once.
template <class V>
V& Archive::cell(std::map<std::string, std::vector<V>>& cols, const std::string& name, const H5::PredType& t) {
  auto& col = cols[name];
  if (saving_) {
    if (row_ == 0) cols_->order.push_back(name);
    col.push_back(V{});
  } else if (col.empty()) {
    read_vec(g_, name, col, t);
  }
  if (row_ >= col.size())
    throw InputError("checkpoint table column '" + name + "' has " + std::to_string(col.size()) +
                     " rows, row " + std::to_string(row_) + " asked; allowed: a checkpoint written by this molesim");
  return col[row_];
}
double& Archive::real_cell(const std::string& name) { return cell(cols_->real, name, H5::PredType::NATIVE_DOUBLE); }
std::int64_t& Archive::int_cell(const std::string& name) { return cell(cols_->integer, name, H5::PredType::NATIVE_INT64); }
void Archive::write_columns(const Columns& c) {
  for (const auto& name : c.order) {
    if (auto r = c.real.find(name); r != c.real.end()) write_vec(g_, name, r->second, H5::PredType::NATIVE_DOUBLE);
    else write_vec(g_, name, c.integer.at(name), H5::PredType::NATIVE_INT64);
  }
}

void Archive::operator()(const std::string& name, double& v) {
  if (cols_) {
    double& c = real_cell(name);
    if (saving_) c = v;
    else v = c;
  } else if (saving_) h5::attr(g_, name, v);
  else v = h5::attr_double(g_, name);
}
void Archive::operator()(const std::string& name, long& v) {
  if (cols_) {
    std::int64_t& c = int_cell(name);
    if (saving_) c = v;
    else v = static_cast<long>(c);
  } else if (saving_) attr_i64(g_, name, v);
  else v = static_cast<long>(read_i64(g_, name));
}
void Archive::operator()(const std::string& name, int& v) {
  if (cols_) {
    std::int64_t& c = int_cell(name);
    if (saving_) c = v;
    else v = static_cast<int>(c);
  } else if (saving_) attr_i64(g_, name, v);
  else v = static_cast<int>(read_i64(g_, name));
}
void Archive::operator()(const std::string& name, std::size_t& v) {
  if (cols_) {
    std::int64_t& c = int_cell(name);
    if (saving_) c = static_cast<std::int64_t>(v);
    else v = static_cast<std::size_t>(c);
  } else if (saving_) attr_i64(g_, name, static_cast<std::int64_t>(v));
  else v = static_cast<std::size_t>(read_i64(g_, name));
}
void Archive::operator()(const std::string& name, bool& v) {
  if (cols_) {
    std::int64_t& c = int_cell(name);
    if (saving_) c = v ? 1 : 0;
    else v = c != 0;
  } else if (saving_) attr_i64(g_, name, v ? 1 : 0);
  else v = read_i64(g_, name) != 0;
}
void Archive::operator()(const std::string& name, std::string& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is a string, not a scalar");
  if (saving_) h5::attr(g_, name, v);
  else v = h5::attr_str(g_, name);
}
void Archive::operator()(const std::string& name, std::vector<double>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  if (saving_) write_vec(g_, name, v, H5::PredType::NATIVE_DOUBLE);
  else read_vec(g_, name, v, H5::PredType::NATIVE_DOUBLE);
}
void Archive::operator()(const std::string& name, std::vector<int>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  if (saving_) write_vec(g_, name, v, H5::PredType::NATIVE_INT);
  else read_vec(g_, name, v, H5::PredType::NATIVE_INT);
}
void Archive::operator()(const std::string& name, std::vector<std::uint32_t>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  if (saving_) write_vec(g_, name, v, H5::PredType::NATIVE_UINT32);
  else read_vec(g_, name, v, H5::PredType::NATIVE_UINT32);
}
void Archive::operator()(const std::string& name, std::vector<std::uint8_t>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  if (saving_) write_vec(g_, name, v, H5::PredType::NATIVE_UINT8);
  else read_vec(g_, name, v, H5::PredType::NATIVE_UINT8);
}
void Archive::operator()(const std::string& name, std::vector<std::int8_t>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  if (saving_) write_vec(g_, name, v, H5::PredType::NATIVE_INT8);
  else read_vec(g_, name, v, H5::PredType::NATIVE_INT8);
}
void Archive::operator()(const std::string& name, std::vector<granular::Vec2>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  std::vector<double> flat;
  if (saving_)
    for (const auto& p : v) { flat.push_back(p.x); flat.push_back(p.y); }
  (*this)(name, flat);
  if (!saving_) {
    v.assign(flat.size() / 2, {});
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = {flat[2 * k], flat[2 * k + 1]};
  }
}
void Archive::operator()(const std::string& name, std::vector<std::vector<std::uint32_t>>& v) {
  if (cols_) throw std::logic_error("Archive::table: member '" + name + "' is an array, not a scalar");
  // CSR: offsets + items
  std::vector<std::uint32_t> items;
  std::vector<std::uint32_t> start{0};
  if (saving_)
    for (const auto& e : v) {
      items.insert(items.end(), e.begin(), e.end());
      start.push_back(static_cast<std::uint32_t>(items.size()));
    }
  (*this)(name + ".start", start);
  (*this)(name + ".items", items);
  if (!saving_) {
    v.assign(start.empty() ? 0 : start.size() - 1, {});
    for (std::size_t k = 0; k < v.size(); ++k) v[k].assign(items.begin() + start[k], items.begin() + start[k + 1]);
  }
}

void archive(Archive& a, granular::BedState& s) { fields(a, s); }

void archive(Archive& a, granular::Simulation::Memory& m) {
  Archive nl = a.sub("neighbours");
  nl("start", m.nl.start);
  nl("j", m.nl.j);
  nl("i", m.nl.i);
  nl("shift", m.nl.shift);
  nl("near_bottom", m.nl.near_bottom);
  nl("x_ref", m.nl.x_ref);
  nl("y_ref", m.nl.y_ref);
  nl("builds", m.nl.builds);
  Archive g = nl.sub("grid");
  g("y0", m.nl.grid.y0);
  g("cell_w", m.nl.grid.cell_w);
  g("cell_h", m.nl.grid.cell_h);
  g("nx", m.nl.grid.nx);
  g("ny", m.nl.grid.ny);
  g("start", m.nl.grid.start);
  g("items", m.nl.grid.items);
  g("cell_of", m.nl.grid.cell_of);
  g("sorted", m.nl.grid.sorted);
  Archive w = a.sub("force_work");
  w("threads", m.work.threads);
  w("fx", m.work.fx);
  w("fy", m.work.fy);
  w("tq", m.work.tq);
  w("evaluations", m.work.evaluations);
  w("body_candidates", m.work.body_candidates);
  w("body_ref", m.work.body_ref);
  w("body_ref_th", m.work.body_ref_th);
  w("pair_xi", m.work.pair_xi);  // Spring law's tangential springs (empty under the viscous law)
  w("wall_xi", m.work.wall_xi);
  w("body_xi", m.work.body_xi);
  w("id_count", m.work.id_count);
  w.list("body", m.work.body, [](Archive& e, granular::BodyLoad& L) {
    e("fx", L.fx);
    e("fy", L.fy);
    e("tq", L.tq);
    e("contacts", L.contacts);
  });
  a("acc", m.acc);
  a("last_mean_force", m.last_mean_force);
  {
    std::vector<std::uint32_t> idx;
    std::vector<double> f;
    for (const auto& [i, v] : m.surface_load) { idx.push_back(i); f.push_back(v); }
    a("surface_load.index", idx);
    a("surface_load.force", f);
    if (!a.saving()) {
      m.surface_load.clear();
      for (std::size_t k = 0; k < idx.size(); ++k) m.surface_load.emplace_back(idx[k], f[k]);
    }
  }
  a("need_rebuild", m.need_rebuild);
  a("primed", m.primed);
  a("steps", m.steps);
}

void archive(Archive& a, mole::MoleState& s) { fields(a, s); }

void archive(Archive& a, Snapshot& s) { fields(a, s); }

void archive(Archive& a, ImpactResult& r) { fields(a, r); }

void archive(Archive& a, HammerResult& r) { fields(a, r); }

void archive(Archive& a, BedInfo& b) { fields(a, b); }

void archive_running_bed(Archive& a, granular::BedState& s, granular::Simulation& sim) {
  Archive st = a.sub("bed_state");
  archive(st, s);
  granular::Simulation::Memory mem;
  if (a.saving()) mem = sim.memory();
  Archive ma = a.sub("memory");
  archive(ma, mem);
  if (!a.saving()) sim.restore(std::move(mem));
}

// ---------------------------------------------------------------------------------------------

Slot::Slot(std::string path, double every_s, bool keep_result)
    : path_(std::move(path)), every_(every_s), keep_(keep_result), last_(std::chrono::steady_clock::now()) {}

bool Slot::due() const {
  return !read_only_ && every_ > 0.0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count() >= every_;
}

void Slot::write(const std::string& kind, const std::function<void(Archive&)>& fill) {
  if (read_only_) return;
  {
    std::lock_guard<std::mutex> lock(h5_mutex());
    h5::AtomicH5 f(path_);
    H5::Group root = f.root();
    h5::attr(root, "kind", kind);
    h5::attr(root, "format", static_cast<double>(kFormat));
    Archive a(root, true);
    fill(a);
    f.commit();
  }
  last_ = std::chrono::steady_clock::now();
}

void Slot::save(const std::function<void(Archive&)>& fill) { write("state", fill); }

void Slot::save_result(const std::function<void(Archive&)>& fill) {
  if (keep_) write("result", fill);
}

bool Slot::load(const std::string& kind, const std::function<void(Archive&)>& read) {
  std::lock_guard<std::mutex> lock(h5_mutex());
  if (!fs::exists(path_)) return false;
  try {
    H5::H5File f(path_, H5F_ACC_RDONLY);
    H5::Group root = f.openGroup("/");
    if (h5::attr_str(root, "kind") != kind) return false;
    Archive a(root, false);
    read(a);
  } catch (const H5::Exception& e) {
    throw InputError("checkpoint '" + path_ + "' cannot be read (" + e.getDetailMsg() + "); allowed: a checkpoint written by this molesim");
  }
  last_ = std::chrono::steady_clock::now();
  return true;
}

std::unique_ptr<Checkpoints> Checkpoints::start(const std::string& dir, double every_s, const Manifest& m) {
  auto ck = std::unique_ptr<Checkpoints>(new Checkpoints());
  ck->dir_ = dir_of(dir);
  ck->every_ = every_s;
  ck->manifest_ = m;
  std::error_code ec;
  fs::remove_all(ck->dir_, ec);  // an earlier run's checkpoints in the same directory
  fs::create_directories(ck->dir_, ec);
  if (ec) throw InputError("--out '" + dir + "': cannot create " + ck->dir_ + " (" + ec.message() + ")");
  std::lock_guard<std::mutex> lock(h5_mutex());
  h5::AtomicH5 f(ck->dir_ + "/manifest.h5");
  H5::Group root = f.root();
  h5::attr(root, "format", static_cast<double>(kFormat));
  Archive a(root, true);
  Manifest& mm = ck->manifest_;
  a("command", mm.command);
  a("scenario", mm.scenario);
  a("origin", mm.origin);
  a("threads", mm.threads);
  Archive bi = a.sub("bed_info");
  archive(bi, mm.bed_info);
  Archive bed = a.sub("bed");
  archive(bed, mm.bed);
  f.commit();
  return ck;
}

std::unique_ptr<Checkpoints> Checkpoints::open(const std::string& dir) {
  const std::string cdir = dir_of(dir), man = cdir + "/manifest.h5";
  if (!fs::is_directory(dir)) throw InputError("resume '" + dir + "': no such directory; allowed: the --out directory of a run");
  if (!fs::exists(man)) {
    if (fs::exists(dir + "/summary.json"))
      throw InputError("resume '" + dir + "': the run has finished (summary.json is written, no checkpoint left); nothing to resume");
    throw InputError("resume '" + dir + "': no checkpoint (" + man + " missing); allowed: the directory of a run started with run.checkpoint_every > 0");
  }
  auto ck = std::unique_ptr<Checkpoints>(new Checkpoints());
  ck->dir_ = cdir;
  std::lock_guard<std::mutex> lock(h5_mutex());
  try {
    H5::H5File f(man, H5F_ACC_RDONLY);
    H5::Group root = f.openGroup("/");
    const double format = h5::attr_double(root, "format");
    if (!(format >= kOldestReadable && format <= kFormat))
      throw InputError("resume '" + dir + "': checkpoint format " + std::to_string(format) + "; allowed: formats " +
                       std::to_string(kOldestReadable) + " to " + std::to_string(kFormat));
    Archive a(root, false);
    Manifest& m = ck->manifest_;
    a("command", m.command);
    a("scenario", m.scenario);
    a("origin", m.origin);
    a("threads", m.threads);
    Archive bi = a.sub("bed_info");
    archive(bi, m.bed_info);
    Archive bed = a.sub("bed");
    archive(bed, m.bed);
  } catch (const H5::Exception& e) {
    throw InputError("resume '" + dir + "': " + man + " cannot be read (" + e.getDetailMsg() + ")");
  }
  ck->every_ = Scenario::from_string(ck->manifest_.scenario, {}, man).f("run.checkpoint_every");
  return ck;
}

Slot* Checkpoints::slot(std::size_t k, bool keep_result) {
  std::lock_guard<std::mutex> lock(mu_);
  auto& s = slots_[k];
  if (!s) {
    s = std::make_unique<Slot>(dir_ + "/" + std::to_string(k) + ".h5", every_, keep_result);
    if (read_only_) s->set_read_only();
  }
  return s.get();
}

void Checkpoints::finish() {
  if (read_only_) return;
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

}  // namespace molesim::io
