// Small helpers on the HDF5 C API shared by the formats that live in HDF5 files (datafile/: datasets;
// simulation/: run files). Header-only: the part that includes it links hdf5::hdf5 itself, so pdma::core (and the
// installed pdma::infer package above it) does not depend on HDF5. Not installed.
#pragma once

#include <utility>

#include <hdf5.h>

namespace pdma::hdf5 {

/// Owns one HDF5 identifier and closes it with the matching H5?close (H5Fclose, H5Dclose, ...). Move-only.
class Handle {
 public:
  Handle() = default;
  /// Takes `id` (may be negative: an invalid handle) and the function that closes it.
  Handle(hid_t id, herr_t (*closer)(hid_t)) noexcept : id_(id), closer_(closer) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  /// The identifier (H5I_INVALID_HID when empty).
  hid_t get() const noexcept { return id_; }
  /// True when the handle holds an identifier.
  bool valid() const noexcept { return id_ >= 0; }
  explicit operator bool() const noexcept { return valid(); }
  /// Closes the identifier, ignoring failure.
  void reset() noexcept { (void)close(); }
  /// Closes now and returns HDF5's status (for files, whose close writes metadata and can fail).
  herr_t close() noexcept {
    herr_t r = 0;
    if (id_ >= 0 && closer_) r = closer_(id_);
    id_ = H5I_INVALID_HID;
    return r;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*closer_)(hid_t) = nullptr;
};

/// Turns HDF5's automatic error-stack printing off, once per process: callers report every failure themselves,
/// as an exception naming the file and the operation.
inline void quiet_hdf5() {
  static const bool once = [] {
    H5open();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)once;
}

}  // namespace pdma::hdf5
