// Training checkpoints: "PDMACKPT", format version, fingerprint, then the state in a fixed order (native endianness:
// a checkpoint is for resuming on the machine that wrote it, not an exchange format).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include "internal.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/sha256.hpp"

namespace pdma::trainer::detail {
namespace {

constexpr char kCheckpointMagic[8] = {'P', 'D', 'M', 'A', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kCheckpointVersion = 1;

class Writer {
 public:
  explicit Writer(std::ostream& o) : o_(o) {}
  template <class T>
  void pod(const T& v) { o_.write(reinterpret_cast<const char*>(&v), sizeof v); }
  template <class T>
  void array(const T* p, std::size_t n) {
    pod(static_cast<std::uint64_t>(n));
    o_.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
  }
  void str(const std::string& s) { array(s.data(), s.size()); }
 private:
  std::ostream& o_;
};

class Reader {
 public:
  Reader(std::istream& i, std::string source) : i_(i), source_(std::move(source)) {}
  template <class T>
  T pod() {
    T v{};
    i_.read(reinterpret_cast<char*>(&v), sizeof v);
    if (!i_) fail("truncated");
    return v;
  }
  template <class T>
  void array(T* p, std::size_t expected) {
    const auto n = pod<std::uint64_t>();
    if (n != expected) fail("an array has " + std::to_string(n) + " values, expected " + std::to_string(expected));
    i_.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
    if (!i_) fail("truncated");
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    if (n > (1u << 20)) fail("a string of " + std::to_string(n) + " bytes");
    std::string s(n, '\0');
    i_.read(s.data(), static_cast<std::streamsize>(n));
    if (!i_) fail("truncated");
    return s;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source_ + ": checkpoint: " + what + " (delete it or run without --resume to start over)");
  }
 private:
  std::istream& i_;
  std::string source_;
};

template <class M>
void write_matrices(Writer& w, const std::vector<M>& ms) {
  w.pod(static_cast<std::uint64_t>(ms.size()));
  for (const auto& m : ms) w.array(m.data(), static_cast<std::size_t>(m.size()));
}
template <class M>
void read_matrices(Reader& r, std::vector<M>& ms) {
  if (r.pod<std::uint64_t>() != ms.size()) r.fail("the layer count differs");
  for (auto& m : ms) r.array(m.data(), static_cast<std::size_t>(m.size()));
}

}  // namespace

/// What a checkpoint must match to be resumed: the config (threads excluded: they change the bytes only through
/// the block summation, which does not depend on them) and the dataset.
std::string run_fingerprint(const TrainingData& data, const TrainerConfig& config) {
  nlohmann::json c = config.to_json();
  c.erase("threads");
  const nlohmann::json f = {{"config", c}, {"dataset", data.hash}, {"samples", data.size()}, {"n", data.n_agents}};
  return sha256_hex(f.dump());
}

void save_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, const TrainState& st,
                     const Mlp<float>& net, const Adam<float>& adam, const Mlp<float>& best,
                     const std::vector<EpochLog>& history, const std::vector<std::uint32_t>& order) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error(tmp.string() + ": cannot write the checkpoint");
    Writer w(o);
    o.write(kCheckpointMagic, sizeof kCheckpointMagic);
    w.pod(kCheckpointVersion);
    w.str(fingerprint);
    w.pod(st);
    write_matrices(w, net.W);
    write_matrices(w, net.b);
    write_matrices(w, adam.mW);
    write_matrices(w, adam.vW);
    write_matrices(w, adam.mb);
    write_matrices(w, adam.vb);
    w.pod(adam.step);
    write_matrices(w, best.W);
    write_matrices(w, best.b);
    w.array(history.data(), history.size());
    w.array(order.data(), order.size());
    o.flush();
    if (!o) throw std::runtime_error(tmp.string() + ": write failed");
  }
  {
    // fsync the data before the rename so a crash leaves either the old or the new checkpoint.
    std::FILE* f = std::fopen(tmp.c_str(), "rb+");
    if (f) {
      ::fsync(::fileno(f));
      std::fclose(f);
    }
  }
  std::filesystem::rename(tmp, path);
}

void load_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, TrainState& st,
                     Mlp<float>& net, Adam<float>& adam, Mlp<float>& best, std::vector<EpochLog>& history,
                     std::vector<std::uint32_t>& order) {
  std::ifstream i(path, std::ios::binary);
  if (!i) throw InputError(path.string() + ": no checkpoint to resume from (run without --resume)");
  Reader r(i, path.string());
  char magic[sizeof kCheckpointMagic];
  i.read(magic, sizeof magic);
  if (!i || !std::equal(magic, magic + sizeof magic, kCheckpointMagic)) r.fail("not a pdma trainer checkpoint");
  const auto version = r.pod<std::uint32_t>();
  if (version != kCheckpointVersion) r.fail("format version " + std::to_string(version) + ", expected 1");
  if (r.str() != fingerprint) r.fail("written for another config or dataset");
  st = r.pod<TrainState>();
  read_matrices(r, net.W);
  read_matrices(r, net.b);
  read_matrices(r, adam.mW);
  read_matrices(r, adam.vW);
  read_matrices(r, adam.mb);
  read_matrices(r, adam.vb);
  adam.step = r.pod<long long>();
  best = net;
  read_matrices(r, best.W);
  read_matrices(r, best.b);
  const auto h = r.pod<std::uint64_t>();
  if (h > 1000000) r.fail("history of " + std::to_string(h) + " epochs");
  history.resize(h);
  i.read(reinterpret_cast<char*>(history.data()), static_cast<std::streamsize>(h * sizeof(EpochLog)));
  if (!i) r.fail("truncated");
  r.array(order.data(), order.size());
  if (i.peek() != std::char_traits<char>::eof()) r.fail("trailing bytes");
  if (st.epoch < 1 || st.start > order.size()) r.fail("inconsistent position");
}

}  // namespace pdma::trainer::detail
