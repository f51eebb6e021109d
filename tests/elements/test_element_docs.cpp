// What gst-inspect and the element docs say is what the elements do:
// - every property an element defines has its param spec default equal to a new instance's value
//   (tools, presets and the docs cache read the spec; gst-inspect 1.22 reads the instance);
// - each element's gst-inspect-1.0 text matches its golden copy in tests/elements/inspect/
//   (SG_UPDATE_INSPECT=1 rewrites the copies; review the diff before committing it);
// - every field of a stats message is named in the element's doc comment (its SECTION block).
// - each doc names the engine in lib/ and the element test, and both exist.
#include <gst/gst.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sgtest.h"

namespace {

// Every element the project's plugins register, and the source file that documents it.
const std::map<std::string, std::string> kElements = {
    {"arucostereo", "plugins/aruco-stereo/gstarucostereo.cpp"},
    {"stereotriangulate", "plugins/aruco-stereo/gststereotriangulate.cpp"},
    {"posefilter", "plugins/posefilter/gstposefilter.cpp"},
    {"posesink", "plugins/posefilter/gstposesink.cpp"},
    {"rsisink", "plugins/rsisink/gstrsisink.cpp"},
    {"virtualrigsrc", "plugins/virtualrig/gstvirtualrigsrc.cpp"},
    {"stereopreview", "plugins/preview/gststereopreview.cpp"},
    {"rtpposepay", "plugins/poselink/gstrtpposepay.cpp"},
    {"rtpposedepay", "plugins/poselink/gstrtpposedepay.cpp"},
    {"poselinksink", "plugins/poselink/gstposelinksink.cpp"},
    {"poselinksrc", "plugins/poselink/gstposelinksrc.cpp"},
    {"timecodelatency", "plugins/poselink/gsttimecodelatency.cpp"},
    {"gigecamsrc", "plugins/gigecam/gstgigecamsrc.cpp"},
    {"cellviewsrc", "plugins/virtualrig/gstcellviewsrc.cpp"},
};

std::string ReadFile(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void ReplaceAll(std::string *s, const std::string &from, const std::string &to) {
  if (from.empty()) return;
  for (size_t at = s->find(from); at != std::string::npos; at = s->find(from, at + to.size()))
    s->replace(at, from.size(), to);
}

// The element's doc comment: the SECTION block at the top of its source.
std::string DocBlock(const std::string &element) {
  const std::string src = ReadFile(SgSourcePath(kElements.at(element)));
  const size_t begin = src.find("SECTION:element-" + element);
  ck_assert_msg(begin != std::string::npos, "%s has no SECTION:element-%s doc block",
                kElements.at(element).c_str(), element.c_str());
  return src.substr(begin, src.find("*/", begin) - begin);
}

// Names of the sensorguide elements in the registry.
std::set<std::string> RegisteredElements() {
  std::set<std::string> names;
  GList *plugins = gst_registry_get_plugin_list(gst_registry_get());
  for (GList *p = plugins; p; p = p->next) {
    GstPlugin *plugin = GST_PLUGIN(p->data);
    if (g_strcmp0(gst_plugin_get_source(plugin), "sensorguide") != 0) continue;
    GList *features =
        gst_registry_get_feature_list_by_plugin(gst_registry_get(), gst_plugin_get_name(plugin));
    for (GList *f = features; f; f = f->next)
      if (GST_IS_ELEMENT_FACTORY(f->data)) names.insert(GST_OBJECT_NAME(f->data));
    gst_plugin_feature_list_free(features);
  }
  gst_plugin_list_free(plugins);
  return names;
}

}  // namespace

GST_START_TEST(test_every_element_is_listed) {
  // A new element must be added to kElements, so that the checks below cover it.
  const std::set<std::string> registered = RegisteredElements();
  std::set<std::string> listed;
  for (const auto &[name, file] : kElements) listed.insert(name);
  for (const std::string &name : registered)
    ck_assert_msg(listed.count(name), "element %s is registered but not in kElements",
                  name.c_str());
  for (const std::string &name : listed)
    ck_assert_msg(registered.count(name), "element %s is not registered", name.c_str());
}
GST_END_TEST;

GST_START_TEST(test_param_spec_defaults_are_instance_values) {
  int compared = 0;
  std::string wrong;  // all of them at once: one run names every drifted default
  for (const auto &[name, file] : kElements) {
    GstElement *element = gst_element_factory_make(name.c_str(), nullptr);
    ck_assert_msg(element != nullptr, "cannot make %s", name.c_str());
    guint n = 0;
    GParamSpec **specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(element), &n);
    for (guint i = 0; i < n; ++i) {
      GParamSpec *spec = specs[i];
      // Base classes' properties are theirs to document; an element may retune them in init.
      if (spec->owner_type != G_OBJECT_TYPE(element)) continue;
      if ((spec->flags & G_PARAM_READWRITE) != G_PARAM_READWRITE) continue;
      GValue value = G_VALUE_INIT;
      g_value_init(&value, spec->value_type);
      g_object_get_property(G_OBJECT(element), spec->name, &value);
      const GValue *def = g_param_spec_get_default_value(spec);
      if (g_param_values_cmp(spec, &value, def) != 0) {
        gchar *got = g_strdup_value_contents(&value);
        gchar *doc = g_strdup_value_contents(def);
        wrong += "\n  " + name + "::" + spec->name + ": a new instance has " + got +
                 ", its param spec says " + doc;
        g_free(got);
        g_free(doc);
      }
      g_value_unset(&value);
      ++compared;
    }
    g_free(specs);
    gst_object_unref(element);
  }
  ck_assert_msg(wrong.empty(), "param spec defaults that are not the real ones:%s", wrong.c_str());
  // Seven elements with dozens of settings: a walk that compared few saw nothing.
  ck_assert_msg(compared >= 60, "only %d properties compared", compared);
}
GST_END_TEST;

// gst-inspect-1.0's text with this checkout's paths replaced, so that it is the same anywhere.
static std::string InspectText(const std::string &element) {
  gchar *out = nullptr, *err = nullptr;
  gint status = 0;
  GError *error = nullptr;
  const gchar *argv[] = {"gst-inspect-1.0", "--no-colors", element.c_str(), nullptr};
  ck_assert_msg(g_spawn_sync(nullptr, const_cast<gchar **>(argv), nullptr, G_SPAWN_SEARCH_PATH,
                             nullptr, nullptr, &out, &err, &status, &error),
                "gst-inspect-1.0: %s", error ? error->message : "?");
  ck_assert_msg(g_spawn_check_wait_status(status, nullptr), "gst-inspect-1.0 %s failed: %s",
                element.c_str(), err);
  std::string text(out);
  g_free(out);
  g_free(err);
  ReplaceAll(&text, g_getenv("SG_BUILD_ROOT"), "@BUILD_ROOT@");
  ReplaceAll(&text, g_getenv("SG_SOURCE_ROOT"), "@SOURCE_ROOT@");
  return text;
}

GST_START_TEST(test_inspect_matches_golden) {
  const bool update = g_getenv("SG_UPDATE_INSPECT") != nullptr;
  for (const auto &[name, file] : kElements) {
    const std::string golden = SgSourcePath("tests/elements/inspect/" + name + ".txt");
    const std::string text = InspectText(name);
    ck_assert_msg(text.find("Factory Details") != std::string::npos, "%s: no inspect text",
                  name.c_str());
    if (update) {
      std::ofstream(golden, std::ios::binary) << text;
      g_print("rewrote %s\n", golden.c_str());
      continue;
    }
    const std::string want = ReadFile(golden);
    ck_assert_msg(!want.empty(), "%s has no golden copy %s (SG_UPDATE_INSPECT=1 writes it)",
                  name.c_str(), golden.c_str());
    if (text == want) continue;
    // Name the first line that differs: the reader wants the property, not two whole texts.
    std::istringstream a(text), b(want);
    std::string la, lb;
    int line = 0;
    while (++line, std::getline(a, la) && std::getline(b, lb) && la == lb) {
    }
    ck_abort_msg(
        "gst-inspect-1.0 %s differs from %s at line %d:\n  now:    %s\n  golden: %s\n"
        "If the change is meant, rewrite the copies: SG_UPDATE_INSPECT=1 meson test -C build "
        "test_element_docs, and review the diff",
        name.c_str(), golden.c_str(), line, la.c_str(), lb.c_str());
  }
}
GST_END_TEST;

// Each field of `s` is named in `doc`, either as itself or, for a family like rejected-malformed,
// as the family's placeholder (rejected-REASON) with the member listed in the same doc.
static void CheckFieldsDocumented(const std::string &element, const GstStructure *s) {
  const std::string doc = DocBlock(element);
  ck_assert_msg(doc.find(gst_structure_get_name(s)) != std::string::npos,
                "%s's doc does not name its message %s", element.c_str(),
                gst_structure_get_name(s));
  const int n = gst_structure_n_fields(s);
  ck_assert_int_ge(n, 10);
  for (int i = 0; i < n; ++i) {
    const std::string field = gst_structure_nth_field_name(s, i);
    auto named = [&doc](const std::string &word) {
      for (size_t at = doc.find(word); at != std::string::npos; at = doc.find(word, at + 1)) {
        auto is_word = [](char c) { return g_ascii_isalnum(c) || c == '-' || c == '_'; };
        const size_t end = at + word.size();
        if ((at == 0 || !is_word(doc[at - 1])) && (end >= doc.size() || !is_word(doc[end])))
          return true;
      }
      return false;
    };
    if (named(field)) continue;
    const size_t dash = field.find('-');
    bool family = false;
    if (dash != std::string::npos) {
      const std::string prefix = field.substr(0, dash + 1), member = field.substr(dash + 1);
      family = (named(prefix + "REASON") || named(prefix + "NAME")) && named(member);
    }
    ck_assert_msg(family, "%s: message field '%s' is not documented in %s", element.c_str(),
                  field.c_str(), kElements.at(element).c_str());
  }
}

GST_START_TEST(test_arucostereo_stats_fields_documented) {
  GError *error = nullptr;
  GstElement *pipeline = gst_parse_launch(
      "arucostereo name=m stats-interval=0 ! fakesink "
      "virtualrigsrc camera=left num-buffers=3 ! m.sink_left "
      "virtualrigsrc camera=right num-buffers=3 ! m.sink_right",
      &error);
  ck_assert_msg(pipeline != nullptr, "%s", error ? error->message : "?");
  GstBus *bus = gst_element_get_bus(pipeline);
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  GstStructure *stats = nullptr;
  for (;;) {
    GstMessage *msg = gst_bus_timed_pop_filtered(
        bus, 60 * GST_SECOND,
        GstMessageType(GST_MESSAGE_ELEMENT | GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    ck_assert_msg(msg != nullptr, "no EOS within 60 s");
    const GstMessageType type = GST_MESSAGE_TYPE(msg);
    if (type == GST_MESSAGE_ELEMENT &&
        gst_structure_has_name(gst_message_get_structure(msg), "arucostereo-stats"))
      stats = gst_structure_copy(gst_message_get_structure(msg));
    gst_message_unref(msg);
    ck_assert_msg(type != GST_MESSAGE_ERROR, "pipeline error");
    if (type == GST_MESSAGE_EOS) break;
  }
  gst_element_set_state(pipeline, GST_STATE_NULL);
  ck_assert_msg(stats != nullptr, "no arucostereo-stats message before EOS");
  CheckFieldsDocumented("arucostereo", stats);
  gst_structure_free(stats);
  gst_object_unref(bus);
  gst_object_unref(pipeline);
}
GST_END_TEST;

GST_START_TEST(test_rsisink_stats_fields_documented) {
  // The `stats` property is the structure the rsisink-stats message carries.
  GstElement *sink = gst_element_factory_make("rsisink", nullptr);
  ck_assert(sink != nullptr);
  GstStructure *stats = nullptr;
  g_object_get(sink, "stats", &stats, nullptr);
  ck_assert(stats != nullptr);
  ck_assert(gst_structure_has_name(stats, "rsisink-stats"));
  CheckFieldsDocumented("rsisink", stats);
  gst_structure_free(stats);
  gst_object_unref(sink);
}
GST_END_TEST;

GST_START_TEST(test_docs_name_engine_and_test) {
  // A newcomer finds each element's engine and test in one hop from its doc.
  for (const auto &[name, file] : kElements) {
    const std::string doc = DocBlock(name);
    const size_t engine = doc.find("Engine: lib/");
    ck_assert_msg(engine != std::string::npos, "%s's doc names no engine (Engine: lib/...)",
                  name.c_str());
    const size_t end = doc.find_first_of(" ;,\n", engine + 8);
    const std::string header = doc.substr(engine + 8, end - engine - 8);
    ck_assert_msg(g_file_test(SgSourcePath(header).c_str(), G_FILE_TEST_IS_REGULAR),
                  "%s's doc names engine %s, which does not exist", name.c_str(), header.c_str());
    const std::string test = "tests/elements/test_" + name + ".cpp";
    ck_assert_msg(doc.find(test) != std::string::npos, "%s's doc does not name its test %s",
                  name.c_str(), test.c_str());
    ck_assert_msg(g_file_test(SgSourcePath(test).c_str(), G_FILE_TEST_IS_REGULAR),
                  "%s's test %s does not exist", name.c_str(), test.c_str());
  }
}
GST_END_TEST;

static Suite *element_docs_suite(void) {
  Suite *s = suite_create("element_docs");
  TCase *tc = tcase_create("docs");
  tcase_add_test(tc, test_every_element_is_listed);
  tcase_add_test(tc, test_param_spec_defaults_are_instance_values);
  tcase_add_test(tc, test_inspect_matches_golden);
  tcase_add_test(tc, test_arucostereo_stats_fields_documented);
  tcase_add_test(tc, test_rsisink_stats_fields_documented);
  tcase_add_test(tc, test_docs_name_engine_and_test);
  suite_add_tcase(s, tc);
  return s;
}

GST_CHECK_MAIN(element_docs);
