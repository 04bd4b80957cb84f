// gnuplot figures: generated data + script files, run by pdma/core/gnuplot.hpp.
#include "pdma/simulation/plot.hpp"

#include "pdma/core/format.hpp"
#include "pdma/core/gnuplot.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace pdma::simulation {

namespace fs = std::filesystem;

namespace {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "pdma-plot-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("cannot create a temporary folder for the plot files");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Palette for up to 10 DGs (colour-blind safe first, then repeats with other dash types).
const char* kColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00",
                          "#56B4E9", "#000000", "#F0E442", "#882255", "#999999"};

fs::path figure7(const RunData& run, const fs::path& tmp, const fs::path& png) {
  const int n = run.meta.n_dg;
  const Eigen::Index T = run.time.size();
  const Eigen::Index stride = std::max<Eigen::Index>(1, T / 5000);
  const fs::path dat = tmp / "fig7.dat";
  {
    std::ofstream out(dat);
    out << "# time omega_1..m V_1..m mpP_1..m\n";
    for (Eigen::Index i = 0; i < T; i += (i + stride < T || i == T - 1) ? stride : (T - 1 - i)) {
      out << format_general(run.time[i], 10);
      for (int k = 0; k < n; ++k) out << ' ' << format_general(run.omega(i, k), 10);
      for (int k = 0; k < n; ++k) out << ' ' << format_general(run.v(i, k), 10);
      for (int k = 0; k < n; ++k) out << ' ' << format_general(run.meta.mp[k] * run.p(i, k), 10);
      out << '\n';
      if (i == T - 1) break;
    }
  }
  const fs::path gp = tmp / "fig7.gp";
  std::ofstream s(gp);
  s << "set terminal pngcairo size 1100,1300 font 'Sans,11'\n"
    << "set output " << gnuplot_quoted(png) << "\n"
    << "set datafile commentschars '#'\n"
    << "set grid lc rgb '#dddddd'\n"
    << "set key outside right top spacing 1.1\n"
    << "set lmargin 13\nset rmargin 14\n"
    << "set xrange [" << format_general(run.time[0], 10) << ":"
    << format_general(run.time[T - 1] > run.time[0] ? run.time[T - 1] : run.time[0] + 1, 10) << "]\n"
    << "set multiplot layout 3,1 title "
    << gnuplot_quoted("Case " + run.meta.case_name + ", policy " + run.meta.policy +
                      (run.complete ? "" : " (incomplete run)"))
    << "\n";
  auto panel = [&](const char* title, const char* ylabel, int first_col, bool xlabel) {
    s << "set title " << gnuplot_quoted(title) << "\nset ylabel " << gnuplot_quoted(ylabel) << "\n";
    s << (xlabel ? "set xlabel 'time (s)'\n" : "unset xlabel\n");
    s << "set format y '%.5f'\n";
    s << "plot ";
    for (int k = 0; k < n; ++k) {
      s << (k ? ", \\\n     " : "") << gnuplot_quoted(dat) << " using 1:" << first_col + k
        << " with lines lw 1.6 lc rgb '" << kColours[k % 10] << "' dt " << (1 + k / 10) << " title 'DG" << k + 1 << "'";
    }
    s << "\n";
  };
  panel("(a) DG frequencies", "omega (p.u.)", 2, false);
  panel("(b) DG voltages", "V (p.u.)", 2 + n, false);
  panel("(c) real-power sharing", "m_p P (p.u.)", 2 + 2 * n, true);
  s << "unset multiplot\n";
  s.close();
  run_gnuplot(gp);
  return png;
}

fs::path figure6(const RunData& run, const fs::path& tmp, const fs::path& png) {
  const int n = run.meta.n_dg;
  const std::size_t K = std::max<std::size_t>(1, run.graphs.size());
  const fs::path gp = tmp / "fig6.gp";
  std::ofstream s(gp);
  s << "set terminal pngcairo size " << 460 * K << ",520 font 'Sans,11'\n"
    << "set output " << gnuplot_quoted(png) << "\n"
    << "set multiplot layout 1," << K << " title " << gnuplot_quoted("Communication graph and pinned DGs (orange)")
    << "\n"
    << "unset border\nunset tics\nunset key\nset size ratio -1\nset xrange [-1.35:1.35]\nset yrange [-1.35:1.35]\n";
  const double pi = std::acos(-1.0);
  auto xy = [&](int i, double& x, double& y) {
    const double a = pi / 2 - 2 * pi * i / n;  // DG1 on top, clockwise
    x = std::cos(a);
    y = std::sin(a);
  };
  for (std::size_t k = 0; k < K; ++k) {
    const bool have = k < run.graphs.size();
    const pinning::Graph g = have ? run.graphs[k] : pinning::Graph(n);
    const double t0 = have ? run.graph_time[k] : 0.0;
    const double t1 = k + 1 < run.graph_time.size() ? run.graph_time[k + 1] : (run.time.size() ? run.time[run.time.size() - 1] : 0.0);
    // The set in force at the end of the stage (after re-pinning), and its rate.
    Eigen::Index row = -1;
    for (Eigen::Index i = 0; i < run.time.size(); ++i)
      if (run.time[i] <= t1 + 1e-12 && (k + 1 >= run.graph_time.size() || run.time[i] < t1)) row = i;
    const fs::path edges = tmp / ("fig6-edges-" + std::to_string(k) + ".dat");
    const fs::path nodes = tmp / ("fig6-nodes-" + std::to_string(k) + ".dat");
    {
      std::ofstream e(edges);
      for (const auto& l : g.edges()) {
        double x1, y1, x2, y2;
        xy(l.u, x1, y1);
        xy(l.v, x2, y2);
        e << format_general(x1, 10) << ' ' << format_general(y1, 10) << ' ' << format_general(x2 - x1, 10) << ' '
          << format_general(y2 - y1, 10) << '\n';
      }
      if (g.n_edges() == 0) e << "0 0 0 0\n";
    }
    std::string pinned_list;
    {
      std::ofstream o(nodes);
      for (int i = 0; i < n; ++i) {
        double x, y;
        xy(i, x, y);
        const bool pin = row >= 0 && run.pinned(row, i) != 0;
        const bool act = !have || run.graph_active[k][i];
        if (pin) {
          if (!pinned_list.empty()) pinned_list += ',';
          pinned_list += std::to_string(i + 1);
        }
        const int colour = !act ? 0xFFFFFF : (pin ? 0xF28E2B : 0xD9D9D9);
        o << format_general(x, 10) << ' ' << format_general(y, 10) << ' ' << colour << " \"DG" << i + 1 << "\"\n";
      }
    }
    const char letter = static_cast<char>('a' + static_cast<int>(k % 26));
    std::string title = std::string("(") + letter + ") G^" + letter + ", t = " + format_general(t0, 10) +
                        " s: pinned {" + pinned_list + "}";
    if (row >= 0) title += "\\nrate " + format_general(std::round(run.rate[row] * 1e4) / 1e4, 10) + " 1/s";
    s << "set title \"" << title << "\" noenhanced\n"
      << "plot " << gnuplot_quoted(edges) << " using 1:2:3:4 with vectors nohead lw 1.5 lc rgb '#555555', \\\n"
      << "     " << gnuplot_quoted(nodes) << " using 1:2:3 with points pt 7 ps 5.5 lc rgb variable, \\\n"
      << "     " << gnuplot_quoted(nodes) << " using 1:2 with points pt 6 ps 5.5 lw 1.2 lc rgb '#333333', \\\n"
      << "     " << gnuplot_quoted(nodes) << " using 1:2:4 with labels font 'Sans,9' noenhanced\n";
  }
  s << "unset multiplot\n";
  s.close();
  run_gnuplot(gp);
  return png;
}

}  // namespace

std::vector<fs::path> plot_run(const RunData& run, const fs::path& out_dir, const std::string& stem) {
  (void)find_gnuplot();  // says how to install gnuplot before any work when it is missing
  if (run.time.size() == 0) throw std::runtime_error("the run has no samples to plot");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(out_dir.string() + ": cannot create the output folder: " + ec.message());
  TempDir tmp;
  std::vector<fs::path> out;
  out.push_back(figure7(run, tmp.path(), fs::absolute(out_dir / (stem + "-fig7.png"))));
  out.push_back(figure6(run, tmp.path(), fs::absolute(out_dir / (stem + "-fig6.png"))));
  return out;
}

}  // namespace pdma::simulation
