// The command line itself (app/cli.cpp, CLI11): every command's --help, both spellings of an
// option's value, bad command lines (exit 2, the option named), that --help, --version and a
// bad command line do not start MPI, and the manual page and bash completion written from the
// same definitions.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "shell.hpp"
#include "talus/core/build_info.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;

const std::string kTalus = TALUS_BINARY;

Result run(const std::string& args) {
  return talus_test::shell(kTalus + " " + args);
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const char* kTwoDisks = R"(
title = "two disks"
[[materials]]
name = "grain"
[[laws]]
a = "grain"
b = "grain"
friction = 0.3
[[disks]]
x = 0.0
y = 0.0
radius = 1.0
material = "grain"
[[disks]]
x = 2.5
y = 0.0
radius = 1.0
material = "grain"
vx = -1.0
[solver]
dt = 1e-3
steps = 20
[output]
frame_every = 10
progress_seconds = 0.0
)";

/// The commands `talus --help` lists under "Subcommands:".
std::vector<std::string> commands() {
  const std::string help = run("--help").output;
  std::vector<std::string> out;
  std::istringstream in(help.substr(help.find("Subcommands:")));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line) && line.rfind("  ", 0) == 0) {
    if (line.rfind("   ", 0) == 0) continue;  // a description's next line
    std::istringstream words(line);
    std::string name;
    words >> name;
    if (!name.empty() && name.back() == ',') name.pop_back();
    out.push_back(name);
  }
  return out;
}

/// The option names ("-o", "--output") of `talus COMMAND --help`.
std::vector<std::string> options_of(const std::string& command) {
  const std::string help = run(command + " --help").output;
  std::vector<std::string> out;
  std::istringstream in(help.substr(help.find("Options:")));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("  -", 0) != 0) continue;
    std::istringstream names(line.substr(0, line.find(' ', 2)));
    std::string name;
    while (std::getline(names, name, ','))
      if (name.rfind("-", 0) == 0) out.push_back(name.substr(name.find('-')));
  }
  return out;
}

/// roff's spelling of an option name: every '-' as "\-".
std::string roff(const std::string& name) {
  std::string out;
  for (char c : name) out += c == '-' ? std::string("\\-") : std::string(1, c);
  return out;
}

}  // namespace

TEST(CliOptions, EveryCommandHasItsHelp) {
  const struct {
    std::string command;
    std::vector<std::string> lines;
  } cases[] = {
      {"run",
       {"Usage: talus run [OPTIONS] SCENE.toml", "--set key=value ...", "-o,--output DIR",
        "--overwrite", "--save-problem K[,K...]", "--restart", "--checkpoint-minutes M",
        "(default: 30)", "--checkpoint-steps K", "(default: 0)", "-q,--quiet"}},
      {"prepare",
       {"Usage: talus prepare [OPTIONS] SCENE.toml", "--set key=value ...", "--overwrite",
        "--restart", "--checkpoint-minutes M", "-q,--quiet"}},
      {"check", {"Usage: talus check [OPTIONS] SCENE.toml", "--set key=value ..."}},
      {"analyse",
       {"Usage: talus analyse [OPTIONS] RUN.h5", "-o,--output OUT.h5", "--frames last|all|K",
        "(default: last)", "--overwrite"}},
      {"solve",
       {"Usage: talus solve [OPTIONS] PROBLEM.h5", "--method nlgs|shuffled|relaxed|apgd|tao",
        "(default: nlgs)", "--tolerance T", "(default: 1e-10)", "--max-iterations N",
        "(default: 100000)", "--omega W", "(default: 1.3)", "--tao-scaling jacobi|none",
        "--start warm|cold|SOL.h5", "--rebuild-every K", "(default: 1000)"}},
  };
  for (const auto& c : cases) {
    for (const std::string& form :
         {c.command + " --help", c.command + " -h", "help " + c.command}) {
      const Result r = run(form);
      EXPECT_EQ(r.status, 0) << form << "\n" << r.output;
      for (const auto& line : c.lines)
        EXPECT_TRUE(has(r.output, line)) << form << ": " << line << "\n" << r.output;
    }
  }
  // prepare saves no problem, check neither restarts nor shows -o (which it accepts, unused).
  EXPECT_FALSE(has(run("prepare --help").output, "--save-problem"));
  EXPECT_FALSE(has(run("check --help").output, "--restart"));
  EXPECT_FALSE(has(run("check --help").output, "--output"));
  EXPECT_EQ(run("check " TALUS_SOURCE_DIR "/input/small.toml -o /nonexistent/x").status, 0);
  EXPECT_EQ(run("analyze --help").status, 0);  // the other spelling
}

TEST(CliOptions, TopLevelHelpListsTheCommands) {
  const Result r = run("--help");
  EXPECT_EQ(r.status, 0) << r.output;
  for (const char* c : {"run", "prepare", "check", "analyse", "solve", "man", "completion"})
    EXPECT_TRUE(has(r.output, std::string("  talus ") + c)) << c << "\n" << r.output;
  EXPECT_EQ(run("help").output, r.output);
  const Result none = run("");
  EXPECT_EQ(none.status, 2) << none.output;
  EXPECT_TRUE(has(none.output, "no command given")) << none.output;
}

TEST(CliOptions, ValuesAfterASpaceOrAnEqualsSign) {
  const fs::path dir = talus_test::scratch("cli_options", "forms");
  std::ofstream(dir / "two.toml") << kTwoDisks;
  const std::string scene = (dir / "two.toml").string();
  Result r = run("run " + scene + " --output=" + (dir / "eq").string() +
                 " --set=solver.steps=10 --checkpoint-minutes=0 --checkpoint-steps=5");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "eq" / "talus.h5"));
  EXPECT_TRUE(has(r.output, "step 10/10")) << r.output;
  r = run("run " + scene + " -o " + (dir / "space").string() +
          " --set solver.steps=12 --checkpoint-minutes 0 --checkpoint-steps 5");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "space" / "talus.h5"));
  EXPECT_TRUE(has(r.output, "step 12/12")) << r.output;
  r = run("run " + scene + " --output " + (dir / "long").string() + " -o" +
          (dir / "short").string());  // the last one given wins
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "short" / "talus.h5"));
  EXPECT_FALSE(fs::exists(dir / "long"));
  // Whole numbers may be written as before: 1e3 steps, a seed of 2.5 taken as 2.
  r = run("run /nonexistent/a.toml --checkpoint-steps 1e3 --save-problem=1e1,20");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r.output, "/nonexistent/a.toml")) << r.output;
  r = run("solve /nonexistent/p.h5 --seed 2.5 --max-iterations=1e4");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r.output, "/nonexistent/p.h5 not found")) << r.output;
  // analyse: -o FILE and --output=FILE.
  const fs::path run_file = dir / "space" / "talus.h5";
  r = run("analyse " + run_file.string() + " --output=" + (dir / "a.h5").string() +
          " --frames=all");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "a.h5"));
}

TEST(CliOptions, BadCommandLinesExit2NamingTheOption) {
  const std::string scene = TALUS_SOURCE_DIR "/input/small.toml";
  const struct {
    std::string args, named;
  } cases[] = {
      {"run " + scene + " --no-such-option", "--no-such-option"},
      {"check " + scene + " --restart", "--restart"},
      {"prepare " + scene + " --save-problem 3", "--save-problem"},
      {"solve p.h5 --bogus=1", "--bogus"},
      {"analyse r.h5 --bogus", "--bogus"},
      {"run " + scene + " -o", "--output"},
      {"run " + scene + " --set", "--set"},
      {"run " + scene + " --checkpoint-minutes=-1", "--checkpoint-minutes"},
      {"run " + scene + " --checkpoint-steps 2.5", "--checkpoint-steps"},
      {"run " + scene + " --save-problem 3,x", "--save-problem"},
      {"solve p.h5 --method magic", "--method: needs nlgs, shuffled, relaxed, apgd or tao"},
      {"solve p.h5 --tolerance abc", "--tolerance: needs a number > 0"},
      {"solve p.h5 --omega 2.5", "--omega"},
      {"run", "SCENE.toml is required"},
      {"analyse", "RUN.h5 is required"},
      {"run a.toml b.toml", "b.toml"},
      {"frobnicate", "frobnicate"},
      {"completion zsh", "needs bash"},
  };
  for (const auto& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.output;
    EXPECT_TRUE(has(r.output, c.named)) << c.args << "\n" << r.output;
    EXPECT_TRUE(has(r.output, "--help' for usage")) << c.args << "\n" << r.output;
  }
}

TEST(CliOptions, HelpVersionAndBadInputStartNoMpi) {
  // A PML that does not exist makes MPI_Init fail: the commands below must not call it.
  const std::string broken = "OMPI_MCA_pml=no_such_pml ";
  const Result v = talus_test::shell(broken + kTalus + " --version");
  EXPECT_EQ(v.status, 0) << v.output;
  EXPECT_TRUE(has(v.output, std::string("talus ") + talus::version() + " (git ")) << v.output;
  for (const char* args : {"--help", "run --help", "analyse --help", "solve --help", "man",
                           "completion bash", "help run"})
    EXPECT_EQ(talus_test::shell(broken + kTalus + " " + args + " > /dev/null").status, 0) << args;
  EXPECT_EQ(talus_test::shell(broken + kTalus + " run a.toml --bad").status, 2);
  // The control: a command that does start MPI fails in that environment.
  EXPECT_NE(
      talus_test::shell(broken + kTalus + " check " TALUS_SOURCE_DIR "/input/small.toml").status,
      0);
  // Under mpiexec the version is printed once.
  const Result m = talus_test::shell(talus_test::kMpi + "-n 2 " + kTalus + " --version");
  EXPECT_EQ(m.status, 0) << m.output;
  EXPECT_EQ(m.output.find("talus "), m.output.rfind("talus ")) << m.output;
}

TEST(CliOptions, ManPageIsCurrent) {
  const Result r = run("man");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(TALUS_SOURCE_DIR "/docs/talus.1");
  std::stringstream committed;
  committed << in.rdbuf();
  EXPECT_EQ(r.output, committed.str())
      << "docs/talus.1 is not the output of `talus man`: regenerate it with\n"
         "  build/release/talus man > docs/talus.1";
}

TEST(CliOptions, ManPageAndCompletionCoverEveryCommandAndOption) {
  const std::string man = run("man").output;
  const Result completion = run("completion bash");
  ASSERT_EQ(completion.status, 0) << completion.output;
  const std::vector<std::string> all = commands();
  ASSERT_GE(all.size(), 7u);
  for (const std::string& c : all) {
    EXPECT_TRUE(has(man, ".SS \"talus " + c)) << c;
    EXPECT_TRUE(has(completion.output, "    " + c + ")") ||
                has(completion.output, "    " + c + "|"))
        << c;
    const std::vector<std::string> options = options_of(c);
    EXPECT_FALSE(options.empty()) << c;
    for (const std::string& o : options) {
      EXPECT_TRUE(has(man, "\\fB" + roff(o)) || has(man, ", " + roff(o))) << c << " " << o;
      EXPECT_TRUE(has(completion.output, " " + o + " ") || has(completion.output, "'" + o + " ") ||
                  has(completion.output, " " + o + "'"))
          << c << " " << o;
    }
  }
}

TEST(CliOptions, BashCompletionCompletes) {
  const fs::path dir = talus_test::scratch("cli_options", "completion");
  ASSERT_EQ(
      talus_test::shell(kTalus + " completion bash > " + (dir / "talus.bash").string()).status, 0);
  ASSERT_EQ(talus_test::shell("bash -n " + (dir / "talus.bash").string()).status, 0);
  std::ofstream(dir / "a.toml") << "";
  std::ofstream(dir / "b.h5") << "";
  // Completes the words of the last line, as bash would on <TAB>.
  auto complete = [&](const std::string& words) {
    const std::string script = "source " + (dir / "talus.bash").string() + "; cd " + dir.string() +
                               "; COMP_WORDS=(" + words +
                               "); COMP_CWORD=$((${#COMP_WORDS[@]} - 1)); _talus; echo "
                               "\"${COMPREPLY[*]}\"";
    std::ofstream(dir / "complete.sh") << script << "\n";
    return talus_test::shell("bash " + (dir / "complete.sh").string()).output;
  };
  EXPECT_EQ(complete("talus ru"), "run\n");
  EXPECT_EQ(complete("talus an"), "analyse analyze\n");
  EXPECT_EQ(complete("talus run --check"), "--checkpoint-minutes --checkpoint-steps\n");
  EXPECT_EQ(complete("talus solve --method ''"), "nlgs shuffled relaxed apgd tao\n");
  EXPECT_EQ(complete("talus run ''"), "a.toml\n");
  EXPECT_EQ(complete("talus analyse ''"), "b.h5\n");
  EXPECT_EQ(complete("talus completion ''"), "bash\n");
}
