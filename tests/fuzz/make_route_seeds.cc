// Writes the route-file seeds of corpus/route_{json,csv,geojson}/ with the project's own
// exporter (db::export_route), so that the seeds are what the code writes. Not a fuzz target:
//   build-fuzz/bin/make_route_seeds tests/fuzz/corpus
#include <cmath>
#include <fstream>
#include <iostream>
#include <string>

#include "db/route_file.h"
#include "nav/types.h"

namespace {

magnav::nav::RouteMap make_map(int nodes, double spacing_m, bool with_gaps) {
  std::vector<magnav::nav::RouteNode> out;
  for (int i = 0; i < nodes; ++i) {
    magnav::nav::RouteNode n;
    n.d_m = i * spacing_m;
    n.theta_rad = 0.01 * i;
    n.bz_gauss = 0.40 + 0.05 * std::sin(n.d_m / 1.3);
    n.theta_y_rad = 1.2 + 0.01 * i;
    n.gl_m = with_gaps && i % 3 == 0 ? magnav::nav::kNaN : 1.5 + 0.01 * i;
    n.gr_m = with_gaps && i % 4 == 1 ? magnav::nav::kNaN : 2.0 - 0.01 * i;
    n.x_m = n.d_m * std::cos(0.005 * i);
    n.y_m = n.d_m * std::sin(0.005 * i);
    out.push_back(n);
  }
  return magnav::nav::RouteMap(std::move(out), spacing_m);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_route_seeds CORPUS_DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  struct Seed {
    const char* name;
    int nodes;
    double spacing_m;
    bool gaps;
    const char* description;
  };
  const Seed seeds[] = {{"two_nodes", 2, 0.1, false, ""},
                        {"corridor", 12, 0.1, true, "seed: \"quoted\", UTF-8 \xc3\xa9"},
                        {"coarse", 5, 0.25, true, "line one\nline two"}};
  using magnav::db::RouteFormat;
  for (const auto& s : seeds) {
    magnav::db::RouteDocument doc;
    doc.name = s.name;
    doc.description = s.description;
    doc.map = make_map(s.nodes, s.spacing_m, s.gaps);
    for (RouteFormat f : {RouteFormat::kJson, RouteFormat::kCsv, RouteFormat::kGeoJson}) {
      const std::string ext(magnav::db::to_string(f));
      std::ofstream out(dir + "/route_" + ext + "/" + s.name + "." + ext, std::ios::binary);
      out << magnav::db::export_route(doc, f);
      if (!out) {
        std::cerr << "cannot write " << dir << "/route_" << ext << "\n";
        return 1;
      }
    }
  }
  return 0;
}
