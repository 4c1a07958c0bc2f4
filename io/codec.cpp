#include "io/codec.hpp"

#include <utility>

#include <nlohmann/json.hpp>

#include "io/fields.hpp"

namespace molesim::io::codec {

namespace {

// The field lists of io/fields.hpp over a JSON object, sent as CBOR: doubles as IEEE binary64 (NaN
// and -0 included), integers as integers, so a record rebuilt from the bytes is the record, bit for bit.
class JsonArchive {
 public:
  JsonArchive(nlohmann::json& j, bool saving) : j_(j), saving_(saving) {}
  bool saving() const { return saving_; }
  template <class T>
  void operator()(const char* name, T& v) {
    if (saving_)
      j_[name] = v;
    else
      j_.at(name).get_to(v);
  }
  void operator()(const char* name, std::vector<granular::Vec2>& v) {
    std::vector<double> xy;
    if (saving_)
      for (const auto& p : v) xy.insert(xy.end(), {p.x, p.y});
    (*this)(name, xy);
    if (!saving_) {
      v.resize(xy.size() / 2);
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = {xy[2 * k], xy[2 * k + 1]};
    }
  }
  template <class T, class F>
  void table(const char* name, std::vector<T>& v, F&& each) {  // the HDF5 Archive's columns; here a list
    list(name, v, std::forward<F>(each));
  }
  template <class T, class F>
  void list(const char* name, std::vector<T>& v, F&& each) {
    nlohmann::json& arr = j_[name];
    if (saving_) {
      arr = nlohmann::json::array();
      for (auto& x : v) {
        nlohmann::json e = nlohmann::json::object();
        JsonArchive a(e, true);
        each(a, x);
        arr.push_back(std::move(e));
      }
    } else {
      v.assign(arr.size(), T{});
      for (std::size_t k = 0; k < v.size(); ++k) {
        JsonArchive a(arr[k], false);
        each(a, v[k]);
      }
    }
  }

 private:
  nlohmann::json& j_;
  bool saving_;
};

template <class T>
std::string encode_one(const T& x) {
  nlohmann::json j = nlohmann::json::object();
  JsonArchive a(j, true);
  fields(a, const_cast<T&>(x));  // saving only reads x
  std::string s;
  nlohmann::json::to_cbor(j, s);
  return s;
}

template <class T>
T decode_one(nlohmann::json j) {
  T x;
  JsonArchive a(j, false);
  fields(a, x);
  return x;
}

}  // namespace

std::string encode(const ImpactResult& r) { return encode_one(r); }
ImpactResult decode_impact(const std::string& bytes) { return decode_one<ImpactResult>(nlohmann::json::from_cbor(bytes)); }
std::string encode(const HammerResult& r) { return encode_one(r); }
HammerResult decode_hammer(const std::string& bytes) { return decode_one<HammerResult>(nlohmann::json::from_cbor(bytes)); }

std::string encode(const granular::BedState& bed, const BedInfo& info) {
  nlohmann::json j = {{"bed", nlohmann::json::object()}, {"info", nlohmann::json::object()}};
  JsonArchive b(j["bed"], true), i(j["info"], true);
  fields(b, const_cast<granular::BedState&>(bed));
  fields(i, const_cast<BedInfo&>(info));
  std::string s;
  nlohmann::json::to_cbor(j, s);
  return s;
}

void decode(const std::string& bytes, granular::BedState& bed, BedInfo& info) {
  nlohmann::json j = nlohmann::json::from_cbor(bytes);
  JsonArchive b(j.at("bed"), false), i(j.at("info"), false);
  fields(b, bed);
  fields(i, info);
}

}  // namespace molesim::io::codec
