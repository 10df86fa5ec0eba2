// SIGHUP reloads without a process (server/daemon/reload.h): the plan from live entities and a
// re-read config, and its application through the engine's control API on a ManualClock engine
// (no tick runs: the catalog reflects each change at once). The same behaviour through the real
// daemon and a connected viewer is in reload_test.cc.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_rig.h"
#include "server/daemon/engine.h"
#include "server/daemon/reload.h"
#include "test_support.h"

namespace posecast::daemon {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  return posecast::testing::FreshTempDir("reload_plan_" + name);
}

DaemonConfig Parse(const std::string& text, const std::filesystem::path& dir) {
  ConfigResult r = ParseConfig(text, "reload.toml", dir);
  EXPECT_TRUE(r.config.has_value()) << (r.problems.empty() ? "" : r.problems[0]);
  return r.config.value_or(DaemonConfig{});
}

struct Daemon {
  ManualClock clock{1'000'000'000};
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> log_file{std::tmpfile(), &std::fclose};
  LogRing log{log_file.get()};
  Engine engine{clock, EngineOptions{}, &log};
  std::vector<std::string> declared;

  explicit Daemon(const DaemonConfig& config) {
    std::string error;
    EXPECT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
    std::vector<std::string> problems;
    EXPECT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
    for (const GraphConfig& g : config.graphs) EXPECT_TRUE(engine.AddGraph(g, &problems));
    for (const EntityConfig& e : DeclaredEntities(config)) {
      EXPECT_NE(engine.CreateEntity(e, 0, &error), 0u) << error;
      declared.push_back(e.id);
    }
  }
  ReloadOutcome Reload(const DaemonConfig& next) {
    return ApplyReload(engine, next, "reload.toml", &declared, log);
  }
  uint32_t Id(const std::string& name) const { return engine.FindEntityByName(name); }
  const CatalogEntity* Entity(const std::string& name) const {
    return engine.catalog()->FindEntity(Id(name));
  }
  std::string Log() {
    log.Flush();
    std::rewind(log_file.get());
    std::string text;
    char buffer[4096];
    for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, log_file.get())) > 0;) {
      text.append(buffer, n);
    }
    return text;
  }
};

constexpr const char* kTwo = "[[entities]]\nid = \"a\"\n[[entities]]\nid = \"b\"\n";

TEST(ReloadPlan, KeepsLiveEntitiesRemovesUndeclaredOnesAndCreatesNewOnes) {
  const auto dir = TempDir("basic");
  Daemon d(Parse(kTwo, dir));
  const uint32_t a = d.Id("a"), b = d.Id("b");
  const CatalogEntity* before = d.Entity("a");
  ASSERT_NE(before, nullptr);
  const graph::GraphDef* def = before->def.get();
  // A controller creates an entity the config never declared.
  EntityConfig runtime;
  runtime.id = "runtime";
  std::string error;
  const uint32_t r = d.engine.CreateEntity(runtime, 0, &error);
  ASSERT_NE(r, 0u) << error;

  EXPECT_EQ(d.Reload(Parse("[[entities]]\nid = \"a\"\n[[entities]]\nid = \"c\"\n", dir)),
            ReloadOutcome::kApplied)
      << d.Log();
  EXPECT_EQ(d.Id("a"), a);
  EXPECT_EQ(d.Entity("a")->def.get(), def) << "a live entity keeps its graph instance";
  EXPECT_EQ(d.Id("b"), 0u);
  EXPECT_EQ(d.engine.catalog()->FindEntity(b), nullptr);
  EXPECT_NE(d.Id("c"), 0u);
  EXPECT_EQ(d.Id("runtime"), r) << "entities no config declared are left alone";
  EXPECT_EQ(d.declared, (std::vector<std::string>{"a", "c"}));
  const std::string log = d.Log();
  EXPECT_NE(log.find("entity_removed id=" + std::to_string(b) + " name=b"), std::string::npos)
      << log;
  EXPECT_NE(log.find("entity_created id="), std::string::npos) << log;
  EXPECT_NE(log.find("reload status=ok entities=3 removed=1 replaced=0 created=1"),
            std::string::npos)
      << log;
}

TEST(ReloadPlan, AConfigWithoutEntitiesServesTheDemoEntityAndAFirstDeclarationRemovesIt) {
  const auto dir = TempDir("demo");
  Daemon d(Parse("", dir));
  ASSERT_NE(d.Id("demo"), 0u);
  EXPECT_EQ(d.Reload(Parse(kTwo, dir)), ReloadOutcome::kApplied) << d.Log();
  EXPECT_EQ(d.Id("demo"), 0u);
  EXPECT_NE(d.Id("a"), 0u);
  EXPECT_EQ(d.Reload(Parse("", dir)), ReloadOutcome::kApplied) << d.Log();
  EXPECT_NE(d.Id("demo"), 0u);
  EXPECT_EQ(d.Id("a"), 0u);
}

TEST(ReloadPlan, AChangedGraphRecreatesTheEntityUnderItsIdAndAnEditedGraphFileToo) {
  const auto dir = TempDir("graph");
  { std::ofstream(dir / "g2.toml") << graph::DefaultGraphToml(); }
  const std::string graphs = "[graphs.g2]\npath = \"g2.toml\"\nrig = \"default\"\n";
  Daemon d(Parse(graphs + kTwo, dir));
  const uint32_t a = d.Id("a"), b = d.Id("b");
  const graph::GraphDef* b_def = d.Entity("b")->def.get();

  // a moves to g2: same id, the g2 definition; b untouched.
  EXPECT_EQ(
      d.Reload(Parse(
          graphs + "[[entities]]\nid = \"a\"\ngraph = \"g2\"\n[[entities]]\nid = \"b\"\n", dir)),
      ReloadOutcome::kApplied)
      << d.Log();
  ASSERT_NE(d.Entity("a"), nullptr);
  EXPECT_EQ(d.Id("a"), a);
  EXPECT_EQ(d.Entity("a")->graph, "g2");
  const graph::GraphDef* g2_def = d.Entity("a")->def.get();
  EXPECT_EQ(d.Entity("b")->def.get(), b_def);
  EXPECT_NE(d.Log().find("entity_replaced id=" + std::to_string(a) + " name=a graph=g2"),
            std::string::npos);

  // The same config again: nothing changes.
  const DaemonConfig same =
      Parse(graphs + "[[entities]]\nid = \"a\"\ngraph = \"g2\"\n[[entities]]\nid = \"b\"\n", dir);
  EXPECT_EQ(d.Reload(same), ReloadOutcome::kApplied);
  EXPECT_EQ(d.Entity("a")->def.get(), g2_def);

  // g2.toml edited: a runs the new definition under its id; the catalog lists g2 once.
  { std::ofstream(dir / "g2.toml") << graph::DefaultGraphToml() << "\n# edited\n"; }
  EXPECT_EQ(d.Reload(same), ReloadOutcome::kApplied) << d.Log();
  EXPECT_EQ(d.Id("a"), a);
  EXPECT_NE(d.Entity("a")->def.get(), g2_def);
  EXPECT_EQ(d.Id("b"), b);
  EXPECT_EQ(d.Entity("b")->def.get(), b_def);
  int listed = 0;
  for (const GraphEntry& g : d.engine.catalog()->graphs) listed += g.name == "g2";
  EXPECT_EQ(listed, 1);
}

TEST(ReloadPlan, ABrokenConfigIsRefusedAndChangesNothing) {
  const auto dir = TempDir("refused");
  {
    std::ofstream(dir / "broken.toml")
        << "format = \"posecast-graph/1\"\nrig = \"default\"\n[clips.x]\nsource = \"nope\"\n";
  }
  Daemon d(Parse(kTwo, dir));
  const uint32_t a = d.Id("a"), b = d.Id("b");
  const auto refused = [&](const std::string& text, const std::string& problem) {
    EXPECT_EQ(d.Reload(Parse(text, dir)), ReloadOutcome::kRefused) << text;
    EXPECT_EQ(d.Id("a"), a);
    EXPECT_EQ(d.Id("b"), b);
    EXPECT_EQ(d.Id("c"), 0u);
    EXPECT_EQ(d.declared, (std::vector<std::string>{"a", "b"}));
    const std::string log = d.Log();
    EXPECT_NE(log.find("reload_refused problem=\"" + problem), std::string::npos) << log;
  };
  // A graph that does not load (and an entity on it): nothing is removed or created.
  refused(
      "[graphs.bad]\npath = \"broken.toml\"\nrig = \"default\"\n"
      "[[entities]]\nid = \"c\"\ngraph = \"bad\"\n",
      "broken.toml: clips.x.source: unknown clip 'nope'");
  // An unknown parameter.
  refused("[[entities]]\nid = \"a\"\n[[entities]]\nid = \"c\"\nparams = { sped = 1.0 }\n",
          "entity 'c': unknown parameter 'sped'");
  // Bindings that do not resolve against the graph, named as at startup.
  refused("[[entities]]\nid = \"c\"\n[[entities.bindings]]\naxis = \"lefty\"\nparam = \"sprint\"\n",
          "reload.toml: line 3: entities[0].bindings[0].param: unknown parameter 'sprint'");
  EXPECT_NE(d.Log().find("reload status=refused"), std::string::npos);
}

TEST(ReloadPlan, PlanAloneNamesEachChange) {
  const auto dir = TempDir("plan");
  const DaemonConfig config = Parse(kTwo, dir);
  const graph::LoadResult loaded =
      graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default", ".", "");
  ASSERT_NE(loaded.graph, nullptr);
  const std::shared_ptr<const graph::GraphDef> def = loaded.graph;
  const graph::LoadResult other_loaded =
      graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default", ".", "");
  const std::shared_ptr<const graph::GraphDef> other = other_loaded.graph;
  const GraphLookup lookup = [&](std::string_view name) -> std::shared_ptr<const graph::GraphDef> {
    if (name == "default") return def;
    if (name == "other") return other;
    return nullptr;
  };
  const std::vector<LiveEntity> live = {{1, "a", "default", def.get()},
                                        {2, "b", "default", def.get()},
                                        {3, "gone", "default", def.get()},
                                        {4, "mine", "default", def.get()}};
  const std::vector<std::string> declared = {"a", "b", "gone"};
  std::vector<EntityConfig> wanted = DeclaredEntities(config);
  wanted[1].graph = "other";
  EntityConfig fresh;
  fresh.id = "fresh";
  wanted.push_back(fresh);
  const ReloadPlan plan = PlanReload(live, declared, wanted, lookup, "x.toml");
  EXPECT_TRUE(plan.problems.empty());
  EXPECT_EQ(plan.remove, (std::vector<uint32_t>{3}));
  ASSERT_EQ(plan.replace.size(), 1u);
  EXPECT_EQ(plan.replace[0].first, 2u);
  EXPECT_EQ(plan.replace[0].second.graph, "other");
  ASSERT_EQ(plan.create.size(), 1u);
  EXPECT_EQ(plan.create[0].id, "fresh");

  wanted[1].graph = "missing";
  const ReloadPlan bad = PlanReload(live, declared, wanted, lookup, "x.toml");
  ASSERT_EQ(bad.problems.size(), 1u);
  EXPECT_EQ(bad.problems[0], "entity 'b': unknown graph 'missing'");
  EXPECT_TRUE(bad.remove.empty() && bad.replace.empty() && bad.create.empty());
}

}  // namespace
}  // namespace posecast::daemon
