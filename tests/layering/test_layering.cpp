// lib/'s layering (lib/meson.build, lib_layers): every #include "AREA/..." of an area's files
// names the area itself or one it may use, directly or through the areas it uses; no file of lib/
// includes GStreamer or GLib. The link checks in lib/meson.build hold the same table for calls.
#include <dirent.h>
#include <glib/gstdio.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sgtest.h"

namespace {

using Layers = std::map<std::string, std::set<std::string>>;

// SG_LIB_LAYERS: "core=;geometry=core;robot=geometry,rsi;..." (written by tests/layering).
Layers ParseLayers(const std::string &text) {
  Layers layers;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ';')) {
    const size_t eq = item.find('=');
    ck_assert_msg(eq != std::string::npos, "bad SG_LIB_LAYERS item '%s'", item.c_str());
    std::set<std::string> &uses = layers[item.substr(0, eq)];
    std::stringstream below(item.substr(eq + 1));
    std::string b;
    while (std::getline(below, b, ','))
      if (!b.empty()) uses.insert(b);
  }
  return layers;
}

// The areas `area` may include: itself and, transitively, the areas below it.
std::set<std::string> Reach(const Layers &layers, const std::string &area) {
  std::set<std::string> out{area};
  std::vector<std::string> todo{area};
  while (!todo.empty()) {
    const std::string a = todo.back();
    todo.pop_back();
    for (const std::string &b : layers.at(a))
      if (out.insert(b).second) todo.push_back(b);
  }
  return out;
}

std::vector<std::string> SourcesOf(const std::string &dir) {
  std::vector<std::string> files;
  DIR *d = opendir(dir.c_str());
  ck_assert_msg(d != nullptr, "cannot list %s", dir.c_str());
  while (dirent *e = readdir(d)) {
    const std::string name = e->d_name;
    if (g_str_has_suffix(name.c_str(), ".h") || g_str_has_suffix(name.c_str(), ".cpp"))
      files.push_back(dir + "/" + name);
  }
  closedir(d);
  return files;
}

// Every violation in lib/, one line each.
std::string Violations(const Layers &layers, const std::string &lib_root) {
  static const std::regex kInclude(R"(^\s*#\s*include\s*[<"]([^>"]+)[>"])");
  std::string out;
  for (const auto &[area, uses] : layers) {
    const std::set<std::string> reach = Reach(layers, area);
    for (const std::string &file : SourcesOf(lib_root + "/" + area)) {
      std::ifstream in(file);
      std::string line;
      int n = 0;
      while (std::getline(in, line)) {
        ++n;
        std::smatch m;
        if (!std::regex_search(line, m, kInclude)) continue;
        const std::string inc = m[1];
        const std::string where = file.substr(lib_root.size() + 1) + ":" + std::to_string(n);
        if (inc.rfind("gst/", 0) == 0 || inc.rfind("glib", 0) == 0)
          out += "\n  " + where + ": lib/ has no GStreamer or GLib types: " + inc;
        const size_t slash = inc.find('/');
        if (slash == std::string::npos) continue;
        const std::string to = inc.substr(0, slash);
        if (layers.count(to) && !reach.count(to))
          out += "\n  " + where + ": " + area + " may not use " + to + " (" + inc + ")";
      }
    }
  }
  return out;
}

const char *LayersText() {
  const char *text = g_getenv("SG_LIB_LAYERS");
  ck_assert_msg(text != nullptr, "SG_LIB_LAYERS is not set (run through meson test)");
  return text;
}

}  // namespace

GST_START_TEST(test_table_covers_every_area) {
  // Every folder of lib/ is an area of the table: a new one cannot slip past the check.
  const Layers layers = ParseLayers(LayersText());
  ck_assert_int_ge(layers.size(), 8);
  const std::string root = SgSourcePath("lib");
  DIR *d = opendir(root.c_str());
  ck_assert(d != nullptr);
  while (dirent *e = readdir(d)) {
    const std::string name = e->d_name;
    if (name[0] == '.' || e->d_type != DT_DIR) continue;
    ck_assert_msg(layers.count(name), "lib/%s is not in lib_layers", name.c_str());
  }
  closedir(d);
  for (const auto &[area, uses] : layers) ck_assert_msg(!Reach(layers, area).empty(), "?");
}
GST_END_TEST;

GST_START_TEST(test_includes_follow_the_layers) {
  const Layers layers = ParseLayers(LayersText());
  const std::string found = Violations(layers, SgSourcePath("lib"));
  ck_assert_msg(found.empty(), "includes across lib/'s layering:%s", found.c_str());
}
GST_END_TEST;

GST_START_TEST(test_a_violation_is_found) {
  // The check itself: an area that includes one above it, and GStreamer in lib/, are reported.
  const std::string root = SgTempDir();
  for (const char *area : {"core", "rsi", "robot"}) g_mkdir((root + "/" + area).c_str(), 0755);
  std::ofstream(root + "/rsi/bad.cpp") << "#include \"robot/guidance.h\"\n#include <gst/gst.h>\n";
  std::ofstream(root + "/robot/good.cpp")
      << "#include \"rsi/telegram.h\"\n#include \"core/wire.h\"\n";
  const Layers layers = ParseLayers("core=;rsi=core;robot=rsi");
  const std::string found = Violations(layers, root);
  ck_assert_msg(found.find("rsi/bad.cpp:1: rsi may not use robot") != std::string::npos, "%s",
                found.c_str());
  ck_assert_msg(found.find("rsi/bad.cpp:2: lib/ has no GStreamer") != std::string::npos, "%s",
                found.c_str());
  ck_assert_msg(found.find("good.cpp") == std::string::npos, "%s", found.c_str());
}
GST_END_TEST;

static Suite *layering_suite(void) {
  Suite *s = suite_create("layering");
  TCase *tc = tcase_create("layering");
  tcase_add_test(tc, test_table_covers_every_area);
  tcase_add_test(tc, test_includes_follow_the_layers);
  tcase_add_test(tc, test_a_violation_is_found);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(layering);
