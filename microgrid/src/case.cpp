// Case files: strict reading (pdma/core/json_reader.hpp), unit conversion to system p.u., validation.
#include "pdma/microgrid/case.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"

namespace pdma::microgrid {

double Base::omega() const { return 2.0 * std::numbers::pi * f_Hz; }
double Base::Z() const { return V_V * V_V / S_VA; }

int Case::bus_index(int id) const {
  for (int i = 0; i < n_buses(); ++i)
    if (buses[static_cast<std::size_t>(i)].id == id) return i;
  return -1;
}

int Case::dg_at_bus(int bus) const {
  for (int k = 0; k < n_dgs(); ++k)
    if (dgs[static_cast<std::size_t>(k)].bus == bus) return k;
  return -1;
}

InverterParams pogaku_per_unit() {
  // Pogaku, Prodanovic & Green (2007), Table I (10 kVA inverter): Lf 1.35 mH, rLf 0.1 ohm, Cf 50 uF, Lc 0.35 mH,
  // rLc 0.03 ohm, omega_c 31.41 rad/s, Kpv 0.05 S, Kiv 390 S/s, Kpc 10.5 ohm, Kic 16e3 ohm/s, F 0.75; base 10 kVA,
  // 381 V, 50 Hz (Z_b = 14.516 ohm, omega_b = 314.16 rad/s).
  const double Zb = 381.0 * 381.0 / 1.0e4;
  const double wb = 2.0 * std::numbers::pi * 50.0;
  InverterParams p;
  p.omega_c = 31.41;
  p.rf = 0.1 / Zb;
  p.xf = wb * 1.35e-3 / Zb;
  p.bf = wb * 50e-6 * Zb;
  p.rc = 0.03 / Zb;
  p.xc = wb * 0.35e-3 / Zb;
  p.Kpv = 0.05 * Zb;
  p.Kiv = 390.0 * Zb;
  p.Kpc = 10.5 / Zb;
  p.Kic = 16.0e3 / Zb;
  p.F = 0.75;
  return p;
}

std::string to_string(InverterModel m) { return m == InverterModel::Pogaku ? "pogaku" : "bus-regulated"; }

InverterModel parse_inverter_model(const std::string& s) {
  if (s == "pogaku") return InverterModel::Pogaku;
  if (s == "bus-regulated") return InverterModel::BusRegulated;
  throw std::invalid_argument("inverter: expected \"pogaku\" or \"bus-regulated\", got \"" + s + "\"");
}

Case with_inverter_model(Case c, InverterModel m) {
  c.inverter = m;
  for (Dg& d : c.dgs) d.inverter.model = m;
  return c;
}

bool all_inverters(const Case& c, InverterModel m) {
  return std::all_of(c.dgs.begin(), c.dgs.end(), [m](const Dg& d) { return d.inverter.model == m; });
}

InverterParams inverter_to_system_base(const InverterParams& own, double rating) {
  InverterParams s = own;
  s.rf = own.rf / rating;
  s.xf = own.xf / rating;
  s.rc = own.rc / rating;
  s.xc = own.xc / rating;
  s.Kpc = own.Kpc / rating;
  s.Kic = own.Kic / rating;
  s.bf = own.bf * rating;
  s.Kpv = own.Kpv * rating;
  s.Kiv = own.Kiv * rating;
  return s;
}

namespace {

using io::ObjectReader;

enum class Units { PerUnit, SI };

[[noreturn]] void fail_at(const std::string& source, const std::string& field, const std::string& what) {
  throw InputError(io::field_error(source, field, what));
}

double positive(ObjectReader& r, std::string_view key) {
  const double v = r.get<double>(key);
  if (!(v > 0.0)) r.fail(key, "expected a positive number, got " + std::to_string(v));
  return v;
}
double non_negative(ObjectReader& r, std::string_view key) {
  const double v = r.get<double>(key);
  if (!(v >= 0.0)) r.fail(key, "expected a non-negative number, got " + std::to_string(v));
  return v;
}

/// A series reactance from "X" (p.u. or ohm at f_base) or "L" (henry, SI only), converted to p.u. at f_base.
double reactance(ObjectReader& r, Units u, const Base& b) {
  const bool hasX = r.has("X"), hasL = r.has("L");
  if (hasX && hasL) r.fail("L", "give either X or L, not both");
  if (!hasX && !hasL)
    r.fail("X", std::string("missing (required: the series reactance X") +
                    (u == Units::SI ? " [ohm at f_base] or L [H])" : " [p.u. at f_base])"));
  if (hasL) {
    if (u != Units::SI) r.fail("L", "an inductance in henry needs \"units\": \"si\"; give X in p.u.");
    const double L = r.get<double>("L");
    if (!(L > 0.0)) r.fail("L", "expected a positive inductance [H], got " + std::to_string(L));
    return b.omega() * L / b.Z();
  }
  const double X = r.get<double>("X");
  if (!(X > 0.0)) r.fail("X", "expected a positive reactance, got " + std::to_string(X));
  return u == Units::SI ? X / b.Z() : X;
}

double resistance(ObjectReader& r, Units u, const Base& b) {
  const double R = r.get<double>("R");
  if (!(R >= 0.0)) r.fail("R", "expected a non-negative resistance, got " + std::to_string(R));
  return u == Units::SI ? R / b.Z() : R;
}

int bus_ref(ObjectReader& r, std::string_view key, const std::map<int, int>& ids) {
  const int id = r.get<int>(key);
  auto it = ids.find(id);
  if (it == ids.end()) r.fail(key, "bus " + std::to_string(id) + " is not in \"buses\"");
  return it->second;
}

InverterModel read_inverter_model(ObjectReader& r, std::string_view key, InverterModel fallback) {
  if (!r.has(key)) return fallback;
  const std::string s = r.get<std::string>(key);
  try {
    return parse_inverter_model(s);
  } catch (const std::invalid_argument&) {
    r.fail(key, "expected \"pogaku\" or \"bus-regulated\", got \"" + s + "\"");
  }
  return fallback;
}

InverterParams read_inverter(ObjectReader& r, Units u, const Base& b, double rating_pu, InverterModel fallback) {
  InverterParams p;
  p.model = read_inverter_model(r, "model", fallback);
  p.omega_c = positive(r, "omega_c");
  p.F = non_negative(r, "F");
  if (u == Units::PerUnit) {
    // p.u. of the DG's own rating: inductances as reactance at f_base, capacitance as susceptance at f_base.
    p.rf = non_negative(r, "rf");
    p.xf = positive(r, "Lf");
    p.bf = positive(r, "Cf");
    p.rc = non_negative(r, "rc");
    p.xc = positive(r, "Lc");
    p.Kpv = positive(r, "Kpv");
    p.Kiv = positive(r, "Kiv");
    p.Kpc = positive(r, "Kpc");
    p.Kic = positive(r, "Kic");
    r.finish();
    return inverter_to_system_base(p, rating_pu);
  }
  const double Zb = b.Z(), wb = b.omega();
  p.rf = non_negative(r, "rf") / Zb;
  p.xf = wb * positive(r, "Lf") / Zb;
  p.bf = wb * positive(r, "Cf") * Zb;
  p.rc = non_negative(r, "rc") / Zb;
  p.xc = wb * positive(r, "Lc") / Zb;
  p.Kpv = positive(r, "Kpv") * Zb;
  p.Kiv = positive(r, "Kiv") * Zb;
  p.Kpc = positive(r, "Kpc") / Zb;
  p.Kic = positive(r, "Kic") / Zb;
  r.finish();
  return p;
}

}  // namespace

Case parse_case(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": expected a JSON object at the top level, got " + io::json_type_name(j));
  ObjectReader root(j, source);
  Case c;
  c.source = source;
  c.name = root.get<std::string>("name");
  c.description = root.get_or<std::string>("description", "");
  const std::string units = root.get<std::string>("units");
  Units u;
  if (units == "pu") u = Units::PerUnit;
  else if (units == "si") u = Units::SI;
  else root.fail("units", "expected \"pu\" or \"si\", got \"" + units + "\"");
  {
    ObjectReader b = root.object("base");
    c.base.S_VA = positive(b, "S_VA");
    c.base.V_V = positive(b, "V_V");
    c.base.f_Hz = positive(b, "f_Hz");
    b.finish();
  }
  const Base& B = c.base;
  const double wb = B.omega(), Zb = B.Z(), Sb = B.S_VA, Vb = B.V_V;
  c.rN = positive(root, "virtual_resistance");
  c.inverter = read_inverter_model(root, "inverter", InverterModel::Pogaku);
  if (u == Units::SI) c.rN /= Zb;

  // Buses.
  std::map<int, int> bus_ids;
  {
    const nlohmann::json& arr = root.at("buses");
    if (!arr.is_array() || arr.empty()) fail_at(source, "buses", "expected a non-empty array of bus objects");
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string f = "buses[" + std::to_string(i) + "]";
      if (!arr[i].is_object()) fail_at(source, f, "expected an object {\"id\": ...}, got " + io::json_type_name(arr[i]));
      ObjectReader r(arr[i], source, f);
      Bus bus;
      bus.id = r.get<int>("id");
      bus.name = r.get_or<std::string>("name", "");
      r.finish();
      if (!bus_ids.emplace(bus.id, static_cast<int>(c.buses.size())).second)
        r.fail("id", "duplicate bus id " + std::to_string(bus.id));
      c.buses.push_back(bus);
    }
  }

  // Lines.
  {
    const nlohmann::json& arr = root.at("lines");
    if (!arr.is_array()) fail_at(source, "lines", "expected an array of line objects");
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string f = "lines[" + std::to_string(i) + "]";
      if (!arr[i].is_object()) fail_at(source, f, "expected an object, got " + io::json_type_name(arr[i]));
      ObjectReader r(arr[i], source, f);
      Line l;
      l.from = bus_ref(r, "from", bus_ids);
      l.to = bus_ref(r, "to", bus_ids);
      if (l.from == l.to) r.fail("to", "a line must join two different buses");
      l.r = resistance(r, u, B);
      l.x = reactance(r, u, B);
      r.finish();
      c.lines.push_back(l);
    }
  }

  // Loads.
  {
    const nlohmann::json& arr = root.at("loads");
    if (!arr.is_array()) fail_at(source, "loads", "expected an array of load objects");
    std::set<int> load_buses;
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string f = "loads[" + std::to_string(i) + "]";
      if (!arr[i].is_object()) fail_at(source, f, "expected an object, got " + io::json_type_name(arr[i]));
      ObjectReader r(arr[i], source, f);
      Load l;
      l.bus = bus_ref(r, "bus", bus_ids);
      if (!load_buses.insert(l.bus).second)
        r.fail("bus", "duplicate load at bus " + std::to_string(c.buses[static_cast<std::size_t>(l.bus)].id) +
                          " (one load per bus)");
      const std::string model = r.get<std::string>("model");
      if (model == "impedance") {
        l.model = LoadModel::Impedance;
        l.r = resistance(r, u, B);
        l.x = reactance(r, u, B);
      } else if (model == "exponential") {
        l.model = LoadModel::Exponential;
        // An RL equivalent (eq. 7) needs P > 0 and Q > 0.
        l.P0 = positive(r, "P0");
        l.Q0 = positive(r, "Q0");
        l.V0 = positive(r, "V0");
        l.alpha = r.get<double>("alpha");
        l.beta = r.get<double>("beta");
        if (u == Units::SI) {
          l.P0 /= Sb;
          l.Q0 /= Sb;
          l.V0 /= Vb;
        }
      } else {
        r.fail("model", "expected \"impedance\" or \"exponential\", got \"" + model + "\"");
      }
      r.finish();
      c.loads.push_back(l);
    }
  }

  // DGs.
  std::map<int, int> dg_ids;
  {
    const nlohmann::json& arr = root.at("dgs");
    if (!arr.is_array() || arr.empty()) fail_at(source, "dgs", "expected a non-empty array of DG objects");
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string f = "dgs[" + std::to_string(i) + "]";
      if (!arr[i].is_object()) fail_at(source, f, "expected an object, got " + io::json_type_name(arr[i]));
      ObjectReader r(arr[i], source, f);
      Dg d;
      d.id = r.get<int>("id");
      if (d.id < 1) r.fail("id", "expected a DG id >= 1, got " + std::to_string(d.id));
      if (!dg_ids.emplace(d.id, static_cast<int>(c.dgs.size())).second)
        r.fail("id", "duplicate DG id " + std::to_string(d.id));
      d.bus = bus_ref(r, "bus", bus_ids);
      for (const Dg& o : c.dgs)
        if (o.bus == d.bus)
          r.fail("bus", "bus " + std::to_string(c.buses[static_cast<std::size_t>(d.bus)].id) +
                            " already has DG " + std::to_string(o.id) + " (one DG per bus)");
      d.mp = positive(r, "mp");
      d.nq = positive(r, "nq");
      d.rating = positive(r, "rating");
      if (u == Units::SI) {
        d.mp *= Sb / wb;  // rad/s per W -> p.u. frequency per p.u. power
        d.nq *= Sb / Vb;  // V per var -> p.u.
        d.rating /= Sb;
      }
      d.omega_nl = r.get_or<double>("omega_nl", u == Units::SI ? wb : 1.0);
      d.V_nl = r.get_or<double>("V_nl", u == Units::SI ? Vb : 1.0);
      if (u == Units::SI) {
        d.omega_nl /= wb;
        d.V_nl /= Vb;
      }
      if (!(d.omega_nl > 0.0)) r.fail("omega_nl", "expected a positive frequency set point");
      if (!(d.V_nl > 0.0)) r.fail("V_nl", "expected a positive voltage set point");
      if (!r.has("inverter"))
        r.fail("inverter", "missing (required: the DG's inverter, LCL-filter and controller parameters "
                           "omega_c, rf, Lf, Cf, rc, Lc, Kpv, Kiv, Kpc, Kic, F)");
      if (!r.at("inverter").is_object()) r.fail("inverter", "expected an object of inverter parameters");
      ObjectReader inv = r.object("inverter");
      d.inverter = read_inverter(inv, u, B, d.rating, c.inverter);
      r.finish();
      c.dgs.push_back(d);
    }
  }
  const int ref_id = root.get_or<int>("reference_dg", c.dgs.front().id);
  {
    auto it = dg_ids.find(ref_id);
    if (it == dg_ids.end()) root.fail("reference_dg", "DG " + std::to_string(ref_id) + " is not in \"dgs\"");
    c.reference_dg = it->second;
  }

  {
    const std::string ctl = root.get_or<std::string>("control", "secondary");
    if (ctl == "secondary") c.control = ControlMode::Secondary;
    else if (ctl == "primary") c.control = ControlMode::Primary;
    else root.fail("control", "expected \"secondary\" or \"primary\", got \"" + ctl + "\"");
  }
  // Secondary control.
  if (root.has("secondary")) {
    ObjectReader s = root.object("secondary");
    Secondary& sc = c.secondary;
    sc.omega_ref = s.get_or<double>("omega_ref", u == Units::SI ? wb : 1.0);
    sc.V_ref = s.get_or<double>("V_ref", u == Units::SI ? Vb : 1.0);
    if (u == Units::SI) {
      sc.omega_ref /= wb;
      sc.V_ref /= Vb;
    }
    if (!(sc.omega_ref > 0.0)) s.fail("omega_ref", "expected a positive frequency");
    if (!(sc.V_ref > 0.0)) s.fail("V_ref", "expected a positive voltage");
    sc.Cv = non_negative(s, "Cv");
    sc.C_omega = non_negative(s, "C_omega");
    sc.CP = non_negative(s, "CP");
    sc.Cgv = non_negative(s, "Cgv");
    sc.Cg_omega = non_negative(s, "Cg_omega");
    const nlohmann::json& links = s.at("communication");
    if (!links.is_array()) s.fail("communication", "expected an array of [dg, dg] pairs");
    std::set<std::pair<int, int>> seen;
    for (std::size_t i = 0; i < links.size(); ++i) {
      const std::string f = s.field("communication") + "[" + std::to_string(i) + "]";
      const auto pair = s.convert<std::vector<int>>(links[i], f);
      if (pair.size() != 2) fail_at(source, f, "expected a pair [dg, dg]");
      int a = -1, b = -1;
      for (int t = 0; t < 2; ++t) {
        auto it = dg_ids.find(pair[static_cast<std::size_t>(t)]);
        if (it == dg_ids.end())
          fail_at(source, f, "DG " + std::to_string(pair[static_cast<std::size_t>(t)]) + " is not in \"dgs\"");
        (t == 0 ? a : b) = it->second;
      }
      if (a == b) fail_at(source, f, "a self-link is not allowed");
      if (!seen.emplace(std::min(a, b), std::max(a, b)).second) fail_at(source, f, "duplicate link");
    }
    sc.links.assign(seen.begin(), seen.end());
    const auto pinned = s.get<std::vector<int>>("pinned");
    std::set<int> pset;
    for (std::size_t i = 0; i < pinned.size(); ++i) {
      auto it = dg_ids.find(pinned[i]);
      const std::string f = s.field("pinned") + "[" + std::to_string(i) + "]";
      if (it == dg_ids.end()) fail_at(source, f, "DG " + std::to_string(pinned[i]) + " is not in \"dgs\"");
      if (!pset.insert(it->second).second) fail_at(source, f, "DG " + std::to_string(pinned[i]) + " listed twice");
    }
    sc.pinned.assign(pset.begin(), pset.end());
    s.finish();
  }
  root.finish();
  validate_case(c);
  return c;
}

void validate_case(const Case& c) {
  const std::string& src = c.source.empty() ? std::string("<case>") : c.source;
  const int n = c.n_buses();
  if (n < 1) fail_at(src, "buses", "expected at least one bus");
  if (c.dgs.empty()) fail_at(src, "dgs", "expected at least one DG");
  if (!(c.rN > 0.0)) fail_at(src, "virtual_resistance", "expected a positive virtual resistance");
  for (std::size_t i = 0; i < c.lines.size(); ++i) {
    const Line& l = c.lines[i];
    const std::string f = "lines[" + std::to_string(i) + "]";
    if (l.from < 0 || l.from >= n || l.to < 0 || l.to >= n) fail_at(src, f, "bus index out of range");
    if (!(l.x > 0.0) || !(l.r >= 0.0)) fail_at(src, f, "expected R >= 0 and X > 0");
  }
  for (std::size_t i = 0; i < c.loads.size(); ++i) {
    const Load& l = c.loads[i];
    const std::string f = "loads[" + std::to_string(i) + "]";
    if (l.bus < 0 || l.bus >= n) fail_at(src, f, "bus index out of range");
    if (l.model == LoadModel::Impedance && (!(l.x > 0.0) || !(l.r >= 0.0)))
      fail_at(src, f, "expected R >= 0 and X > 0 (an RL load needs an inductance)");
  }
  for (std::size_t k = 0; k < c.dgs.size(); ++k) {
    const Dg& d = c.dgs[k];
    const std::string f = "dgs[" + std::to_string(k) + "]";
    if (d.bus < 0 || d.bus >= n) fail_at(src, f, "bus index out of range");
    const InverterParams& p = d.inverter;
    if (!(p.omega_c > 0 && p.xf > 0 && p.bf > 0 && p.xc > 0 && p.Kpv > 0 && p.Kiv > 0 && p.Kpc > 0 && p.Kic > 0 &&
          p.rf >= 0 && p.rc >= 0 && p.F >= 0))
      fail_at(src, f + ".inverter", "expected positive omega_c, Lf, Cf, Lc, Kpv, Kiv, Kpc, Kic and non-negative rf, rc, F");
    if (!(d.mp > 0 && d.nq > 0)) fail_at(src, f, "expected positive droops mp and nq");
  }
  // Islands: union-find over the lines; every island needs a DG, and pdma models one island.
  std::vector<int> parent(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) parent[static_cast<std::size_t>(i)] = i;
  auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
    return a;
  };
  for (const Line& l : c.lines) parent[static_cast<std::size_t>(find(l.from))] = find(l.to);
  std::map<int, std::vector<int>> islands;
  for (int i = 0; i < n; ++i) islands[find(i)].push_back(i);
  for (const auto& [root, members] : islands) {
    bool has_dg = false;
    for (int b : members) has_dg = has_dg || c.dg_at_bus(b) >= 0;
    if (!has_dg) {
      std::ostringstream os;
      os << "the island of bus";
      if (members.size() > 1) os << "es";
      for (std::size_t i = 0; i < members.size() && i < 12; ++i)
        os << (i ? ", " : " ") << c.buses[static_cast<std::size_t>(members[i])].id;
      if (members.size() > 12) os << ", ...";
      os << " has no DG (every island needs at least one DG to form its voltage and frequency)";
      fail_at(src, "lines", os.str());
    }
  }
  if (islands.size() > 1)
    fail_at(src, "lines", "the network splits into " + std::to_string(islands.size()) +
                              " islands; a case must be one connected island");
  if (c.reference_dg < 0 || c.reference_dg >= c.n_dgs()) fail_at(src, "reference_dg", "DG index out of range");
  const Secondary& s = c.secondary;
  for (const auto& [a, b] : s.links)
    if (a < 0 || b < 0 || a >= c.n_dgs() || b >= c.n_dgs() || a == b)
      fail_at(src, "secondary.communication", "link between DG indices out of range");
  for (int p : s.pinned)
    if (p < 0 || p >= c.n_dgs()) fail_at(src, "secondary.pinned", "DG index out of range");
}

Case load_case(const std::filesystem::path& path) {
  const nlohmann::json j = io::read_json_file(path);
  return parse_case(j, path.string());
}

}  // namespace pdma::microgrid
