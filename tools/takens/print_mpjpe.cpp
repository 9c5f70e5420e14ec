// SPDX-License-Identifier: Apache-2.0
// takens eval --protocol h36m-mpjpe: the benchmark's table, CSV, JSON and plot (see
// print_mpjpe.hpp).
#include "print_mpjpe.hpp"

#include "output.hpp"

#include "takens/sim/output_file.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace takens::cli {
namespace {

using app::mpjpe::kHorizonsMs;

std::string column(int h_ms) {
  return "mpjpe_" + std::to_string(h_ms) + "ms";
}

const app::MpjpeRow* zero_average(const std::vector<app::MpjpeRow>& rows) {
  for (const auto& r : rows)
    if (r.method == "zero" && r.action == "average") return &r;
  return nullptr;
}

const app::PublishedMpjpe* published_zero() {
  for (const auto& p : app::published_mpjpe())
    if (p.model == "Zero-Vel") return &p;
  return nullptr;
}

std::string fixed(double v, int digits, const char* missing = "") {
  if (!std::isfinite(v)) return missing;
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// A label column of 28 characters: method and action, or a published model's name alone.
void table_row(const std::string& a, const std::string& b, const std::array<double, 8>& v,
               int digits) {
  if (b.empty())
    std::cout << std::left << std::setw(28) << a << std::right;
  else
    std::cout << std::left << std::setw(10) << a << std::setw(18) << b << std::right;
  for (double x : v) std::cout << std::setw(9) << fixed(x, digits, "-");
  std::cout << "\n";
}

void table_header(const std::string& a, const std::string& b) {
  std::cout << std::left << std::setw(10) << a << std::setw(18) << b << std::right;
  for (int h : kHorizonsMs) std::cout << std::setw(9) << (std::to_string(h) + "ms");
  std::cout << "\n";
}

std::array<double, 8> ratio(const std::array<double, 8>& v, const std::array<double, 8>& zero) {
  std::array<double, 8> r{};
  for (std::size_t h = 0; h < r.size(); ++h) r[h] = v[h] / zero[h];
  return r;
}

}  // namespace

void print_mpjpe(const std::vector<app::MpjpeRow>& rows, const MpjpeReport& report,
                 const std::string& format) {
  const auto* zero = zero_average(rows);
  if (format == "csv") {
    write_csv_metadata(std::cout, report.meta,
                       {{"folder", report.folder}, {"actions_missing", report.missing}});
    std::cout << "method,action";
    for (int h : kHorizonsMs) std::cout << "," << column(h);
    std::cout << "\n";
    for (const auto& r : rows) {
      std::cout << csv_field(r.method) << "," << csv_field(r.action);
      for (double v : r.mean_mm) std::cout << "," << fixed(v, 2);
      std::cout << "\n";
    }
    if (report.published)
      for (const auto& p : app::published_mpjpe()) {
        std::cout << csv_field("published: " + p.model) << ","
                  << "average";
        for (double v : p.mean_mm) std::cout << "," << fixed(v, 2);
        std::cout << "\n";
      }
    return;
  }
  if (format == "json") {
    nlohmann::ordered_json out = json_document(report.meta);
    out["folder"] = report.folder;
    out["actions_missing"] = report.missing;
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& r : rows) {
      nlohmann::ordered_json row = {{"method", r.method},
                                    {"action", r.action},
                                    {"windows", r.windows},
                                    {"failed", r.failed},
                                    {"mean_mm", r.mean_mm},
                                    {"median_mm", r.median_mm},
                                    {"worse_than_zero", r.worse_than_zero}};
      if (zero && r.action == "average") row["ratio_to_zero"] = ratio(r.mean_mm, zero->mean_mm);
      list.push_back(std::move(row));
    }
    if (report.published) {
      nlohmann::ordered_json pub = nlohmann::ordered_json::array();
      const auto* pz = published_zero();
      for (const auto& p : app::published_mpjpe()) {
        nlohmann::ordered_json row = {
            {"model", p.model}, {"source", p.source}, {"mean_mm", p.mean_mm}};
        if (pz) row["ratio_to_zero"] = ratio(p.mean_mm, pz->mean_mm);
        pub.push_back(std::move(row));
      }
      out["published"] = std::move(pub);
    }
    out["rows"] = std::move(list);  // last, as in every results file
    print_json(std::cout, out);
    return;
  }
  std::cout << "Human3.6M MPJPE (mm), " << report.folder << ": " << report.actions
            << " actions x 256 windows";
  if (!report.missing.empty()) {
    std::cout << " (absent:";
    for (const auto& m : report.missing) std::cout << " " << m;
    std::cout << ")";
  }
  std::cout << "; methods on " << report.rate_hz << " Hz frames, context " << report.context
            << ", delays " << report.delays << "\n\nmean over windows, mm\n";
  table_header("method", "action");
  for (const auto& r : rows) table_row(r.method, r.action, r.mean_mm, 2);
  std::cout << "\nmedian over windows, mm (mean over actions)\n";
  table_header("method", "");
  for (const auto& r : rows)
    if (r.action == "average") table_row(r.method, "", r.median_mm, 2);
  std::cout << "\nshare of windows worse than zero-velocity (mean over actions)\n";
  table_header("method", "");
  for (const auto& r : rows)
    if (r.action == "average" && r.method != "zero") table_row(r.method, "", r.worse_than_zero, 3);
  if (zero) {
    std::cout << "\nmean / zero-velocity's\n";
    table_header("method", "");
    for (const auto& r : rows)
      if (r.action == "average") table_row(r.method, "", ratio(r.mean_mm, zero->mean_mm), 3);
  }
  if (report.published) {
    std::cout << "\npublished (15 actions; data/published/h36m-mpjpe.csv), mm\n";
    table_header("model", "");
    for (const auto& p : app::published_mpjpe()) table_row(p.model, "", p.mean_mm, 1);
    if (const auto* pz = published_zero()) {
      std::cout << "\npublished / their zero-velocity\n";
      table_header("model", "");
      for (const auto& p : app::published_mpjpe())
        table_row(p.model, "", ratio(p.mean_mm, pz->mean_mm), 3);
    }
  }
  std::cout << "\nfailed forecasts (scored as zero-velocity):";
  for (const auto& r : rows)
    if (r.action == "average") std::cout << " " << r.method << " " << r.failed << "/" << r.windows;
  std::cout << "\n";
}

void plot_mpjpe(const std::vector<app::MpjpeRow>& rows, const MpjpeReport& report,
                const std::string& png_path) {
  sim::OutputFile png(png_path);
  sim::ScratchDir scratch;
  const auto data = scratch.path() / "mpjpe.dat";
  std::ofstream out(data);
  // One gnuplot data block per line: horizon (ms), MPJPE (mm); blocks are separated by two
  // blank lines and drawn with `index`.
  std::vector<std::string> titles;
  std::vector<bool> published;
  for (const auto& r : rows) {
    if (r.action != "average") continue;
    for (std::size_t h = 0; h < kHorizonsMs.size(); ++h)
      out << kHorizonsMs[h] << " " << r.mean_mm[h] << "\n";
    out << "\n\n";
    titles.push_back(r.method);
    published.push_back(false);
  }
  if (report.published)
    for (const auto& p : app::published_mpjpe()) {
      for (std::size_t h = 0; h < kHorizonsMs.size(); ++h)
        if (std::isfinite(p.mean_mm[h])) out << kHorizonsMs[h] << " " << p.mean_mm[h] << "\n";
      out << "\n\n";
      titles.push_back(p.model + " (published)");
      published.push_back(true);
    }
  out.close();
  if (!out) throw sim::Failure("--plot: cannot write in " + scratch.path().string());
  const std::string drawn = (scratch.path() / "plot.png").string();
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1150,650 font 'sans,11'\n"
     << "set output " << gnuplot_quote(drawn) << "\n"
     << "set title "
     << gnuplot_quote("Human3.6M MPJPE, " + report.folder + " (" + std::to_string(report.actions) +
                      " actions)")
     << "\n"
     << "set xlabel 'horizon (ms)'\nset ylabel 'MPJPE (mm)'\nset grid\n"
     << "set key outside right top\nset xrange [0:1050]\n"
     // A diverging method (the paper's DMDd past 600 ms) would flatten every other line.
     << "set yrange [0:" << 1.6 * (zero_average(rows) ? zero_average(rows)->mean_mm.back() : 200)
     << "]\nplot ";
  for (std::size_t i = 0; i < titles.size(); ++i)
    gp << (i ? ", " : "") << gnuplot_quote(data.string()) << " index " << i
       << " with linespoints lw 2 pt 7 ps 0.8 " << (published[i] ? "dt 2 " : "dt 1 ") << "title "
       << gnuplot_quote(titles[i]);
  gp << "\n";
  run_gnuplot(gp.str());
  commit_drawn_png(png, drawn);
}

}  // namespace takens::cli
