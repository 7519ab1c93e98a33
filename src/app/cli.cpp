// The talus command line (CLI11): the application, run / prepare / check, the help, the
// manual page and the bash completion, all from the same option definitions.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "talus/app/run_driver.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/log.hpp"

namespace talus::app {

namespace {

std::string join(const std::vector<std::string>& words, const std::string& separator) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : separator) + w;
  return out;
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, separator)) out.push_back(item);
  return out;
}

/// `text` broken into lines of at most `width` characters (a longer word keeps its line).
std::string wrap(const std::string& text, std::size_t width) {
  std::string out, line, word;
  std::istringstream words(text);
  while (words >> word) {
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
  }
  return out + line;
}

/// The first sentence of a command's description, for the list of commands.
std::string first_sentence(const std::string& text) {
  const auto end = text.find(". ");
  return end == std::string::npos ? text : text.substr(0, end + 1);
}

constexpr std::size_t kHelpWidth = 80;
constexpr std::size_t kHelpColumn = 32;

/// The help's layout: an option's value type after its names, its description wrapped to
/// 80 columns with the default at the end; one sentence per command in the list of commands.
class HelpFormatter : public CLI::Formatter {
 public:
  HelpFormatter() { column_width(kHelpColumn); }
  std::string make_option_opts(const CLI::Option* opt) const override {
    std::string out;
    if (opt->get_type_size() != 0 && !opt->get_type_name().empty())
      out += " " + opt->get_type_name();
    if (opt->get_expected_max() == CLI::detail::expected_max_vector_size &&
        out.find("...") == std::string::npos)
      out += " ...";
    return out;
  }
  std::string make_option_desc(const CLI::Option* opt) const override {
    std::string out = opt->get_description();
    if (opt->get_type_size() != 0 && !opt->get_default_str().empty())
      out += " (default: " + opt->get_default_str() + ")";
    return wrap(out, kHelpWidth - kHelpColumn);
  }
  std::string make_subcommand(const CLI::App* sub) const override {
    std::stringstream out;
    CLI::detail::format_help(out, sub->get_display_name(true),
                             wrap(first_sentence(sub->get_description()), kHelpWidth - kHelpColumn),
                             kHelpColumn);
    return out.str();
  }
  std::string make_description(const CLI::App* app) const override {
    return app->get_description().empty() ? "" : wrap(app->get_description(), kHelpWidth) + "\n";
  }
};

/// Visible sub-commands (the hidden ones have no group).
std::vector<CLI::App*> visible_commands(CLI::App& talus) {
  return talus.get_subcommands([](CLI::App* c) { return !c->get_group().empty(); });
}

std::vector<CLI::Option*> visible_options(CLI::App& command) {
  return command.get_options([](CLI::Option* o) { return !o->get_group().empty(); });
}

/// "-o, --output" of an option; the name of a positional.
std::string option_names(const CLI::Option* o) {
  if (o->get_positional()) return o->get_name(true);
  std::vector<std::string> names;
  for (const auto& s : o->get_snames()) names.push_back("-" + s);
  for (const auto& l : o->get_lnames()) names.push_back("--" + l);
  return join(names, ", ");
}

/// The words of a choices() option, "" otherwise.
std::vector<std::string> choice_words(CLI::Option* o) {
  try {
    o->get_validator("choices");
  } catch (const CLI::OptionNotFound&) {
    return {};
  }
  return split(o->get_type_name(), '|');
}

/// The usage line of a sub-command: "talus run SCENE.toml [options]".
std::string synopsis(CLI::App& command) {
  std::string out = "talus " + command.get_name();
  for (CLI::Option* o : command.get_options([](CLI::Option* p) { return p->get_positional(); })) {
    const std::vector<std::string> words = choice_words(o);
    const std::string name = words.empty() ? o->get_name(true) : join(words, "|");
    out += " " + (o->get_required() ? name : "[" + name + "]");
  }
  return out + " [options]";
}

// ---- run, prepare, check ---------------------------------------------------------------------

void add_scene_commands(CLI::App& talus, Command& chosen, const std::string& command_line) {
  struct Spec {
    const char* name;
    const char* description;
  };
  const Spec specs[] = {
      {"run",
       "Run a scene; writes OUTDIR/<output.file> (HDF5, H5MD layout) and an .xdmf companion for "
       "ParaView. A test scene ([biaxial]) also writes OUTDIR/<name>.summary.json. Under "
       "mpiexec the scene is run by a domain decomposition over the ranks."},
      {"prepare",
       "Make the scene's preparation and write its file: the prepared sample of [sample] "
       "(deposition, relaxation, membranes; sample.file, the relaxation run next to it as "
       "<sample>.relax.h5), or the prepared slope of [slope] (deposition into a "
       "cross-section's layers, settling under gravity, bonds, hold; slope.file, the settling "
       "run next to it as <slope>.settle.h5)."},
      {"check",
       "Validate a scene (every problem listed with file, line and key); runs nothing, writes "
       "nothing."},
  };
  for (const Spec& spec : specs) {
    const std::string name = spec.name;
    auto options = std::make_shared<RunOptions>();
    options->command_line = command_line;
    options->prepare = name == "prepare";
    CLI::App* c = talus.add_subcommand(name, spec.description);
    c->add_option("SCENE.toml", options->scene_path, "the scene file (docs/input.md)")
        ->required()
        ->type_name("");
    c->add_option("--set", options->overrides,
                  "override a scene key, value in TOML syntax (repeatable), e.g. --set "
                  "solver.dt=5e-5 --set 'output.file=\"a.h5\"' --set laws.0.friction=0.4")
        ->type_name("key=value")
        ->default_str("");
    CLI::Option* output = c->add_option("-o,--output", options->output_dir,
                                        "output folder (default: out/<scene name>)")
                              ->type_name("DIR")
                              ->default_str("");
    CLI::Option* overwrite = c->add_flag("--overwrite", options->overwrite,
                                         "replace existing output files (default: refuse)");
    if (name == "check") {  // accepted as before, but check writes nothing
      output->group("");
      overwrite->group("");
    }
    if (name == "run")
      c->add_option("--save-problem", options->save_problem_steps,
                    "save the contact problem of step K (or of each step of a comma list) to "
                    "OUTDIR/<output stem>.problemK.h5 for `talus solve` (serial runs)")
          ->type_name("K[,K...]")
          ->delimiter(',')
          ->transform(integer("a step number >= 1",
                              [](double x) { return x >= 1 && x == std::floor(x) && x < 9e18; }))
          ->default_str("");
    if (name != "check") {
      c->add_flag("--restart", options->restart,
                  "continue from the newest valid checkpoint in OUTDIR/<output stem>.checkpoint "
                  "(start afresh when there is none); same scene and --set options; another "
                  "rank count continues the run, not bit-identically");
      c->add_option("--checkpoint-minutes", options->checkpoint_minutes,
                    "a checkpoint every M minutes of wall time (0: only on SIGUSR1, SIGTERM, "
                    "SIGINT); the last two are kept, all are removed when the run completes")
          ->type_name("M")
          ->check(number("a number >= 0", [](double x) { return x >= 0; }));
      c->add_option("--checkpoint-steps", options->checkpoint_steps,
                    "also a checkpoint every K steps (0: none)")
          ->type_name("K")
          ->transform(integer("a whole number >= 0",
                              [](double x) { return x >= 0 && x == std::floor(x) && x < 9e18; }));
    }
    add_quiet_flag(*c);
    c->callback([&chosen, options, name] {
      chosen.needs_mpi = true;
      chosen.handles_signals = name != "check";
      chosen.run = [options, name](parallel::Comm comm) {
        try {
          return name == "check" ? check_scene(*options, comm) : run_scene(*options, comm);
        } catch (const std::exception& e) {
          log::error(e.what());
          return 1;
        }
      };
    });
  }
}

// ---- help, man, completion -------------------------------------------------------------------

/// Prints on the job's first rank only (these commands start no MPI).
Command print_command(std::function<void(std::ostream&)> print) {
  Command c;
  c.needs_mpi = false;
  c.run = [print](parallel::Comm) {
    if (launcher_rank() == 0) {
      print(std::cout);
      std::cout.flush();
    }
    return 0;
  };
  return c;
}

void add_document_commands(CLI::App& talus, Command& chosen) {
  auto topic = std::make_shared<std::string>();
  CLI::App* help = talus.add_subcommand("help", "This text, or a command's help")->group("");
  help->add_option("COMMAND", *topic, "a command");
  help->callback([&talus, &chosen, topic] {
    CLI::App* about = &talus;
    for (CLI::App* c : talus.get_subcommands({}))
      if (!topic->empty() && c->check_name(*topic)) about = c;
    if (!topic->empty() && about == &talus)
      throw CLI::ValidationError("COMMAND", "no command '" + *topic + "'");
    // App::help() would show the help of the command being run, `help` itself.
    const std::string name = about == &talus ? "talus" : "talus " + about->get_name();
    chosen = print_command([about, name](std::ostream& out) {
      out << about->get_formatter()->make_help(about, name, CLI::AppFormatMode::Normal);
    });
  });

  CLI::App* man = talus.add_subcommand(
      "man", "Print the manual page (roff; docs/talus.1 is a copy): talus man | man -l -");
  man->callback([&talus, &chosen] {
    chosen = print_command([&talus](std::ostream& out) { write_man_page(talus, out); });
  });

  auto shell = std::make_shared<std::string>();
  CLI::App* completion = talus.add_subcommand(
      "completion", "Print a shell completion script: source <(talus completion bash)");
  choices(completion->add_option("SHELL", *shell, "the shell")->required(), {"bash"});
  completion->callback([&talus, &chosen, shell] {  // holds the option's value
    chosen = print_command([&talus](std::ostream& out) { write_bash_completion(talus, out); });
  });
}

}  // namespace

// ---- helpers ---------------------------------------------------------------------------------

CLI::Validator needs(const std::string& what, std::function<bool(const std::string&)> ok) {
  return CLI::Validator(
      [what, ok](std::string& value) {
        return ok(value) ? std::string() : "needs " + what + ", not '" + value + "'";
      },
      "");
}

CLI::Validator number(const std::string& what, std::function<bool(double)> ok) {
  return needs(what, [ok](const std::string& s) {
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    return !s.empty() && *end == '\0' && std::isfinite(x) && ok(x);
  });
}

CLI::Validator integer(const std::string& what, std::function<bool(double)> ok) {
  CLI::Validator check = number(what, ok);
  return CLI::Validator(
      [check](std::string& value) {
        std::string message = check(value);
        if (message.empty())
          value = std::to_string(static_cast<long long>(std::strtod(value.c_str(), nullptr)));
        return message;
      },
      "");
}

CLI::Option* choices(CLI::Option* option, const std::vector<std::string>& words) {
  std::string what;
  for (std::size_t k = 0; k < words.size(); ++k)
    what += (k == 0 ? "" : k + 1 == words.size() ? " or " : ", ") + words[k];
  CLI::Validator check = needs(what, [words](const std::string& s) {
    return std::find(words.begin(), words.end(), s) != words.end();
  });
  check.name("choices");
  return option->type_name(join(words, "|"))->check(check);
}

void add_quiet_flag(CLI::App& command) {
  command.add_flag_callback(
      "-q,--quiet", [] { log::set_level(log::Level::warning); }, "warnings and errors only");
}

int launcher_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"})
    if (const char* value = std::getenv(name)) return std::atoi(value);
  return 0;
}

int usage_error(const std::string& message, const std::string& command) {
  if (launcher_rank() == 0) {
    log::error(message);
    std::fprintf(stderr, "run 'talus %s--help' for usage\n",
                 command.empty() ? "" : (command + " ").c_str());
  }
  return 2;
}

void build_cli(CLI::App& talus, Command& chosen, const std::string& command_line) {
  talus.description(
      "talus - contact dynamics (NSCD, Moreau-Jean) of cohesive granular geomaterials");
  talus.name("talus");
  talus.formatter(std::make_shared<HelpFormatter>());
  talus.option_defaults()->always_capture_default()->multi_option_policy(
      CLI::MultiOptionPolicy::TakeLast);
  talus.set_version_flag("--version", [] {
    std::string v = "talus ";
    v += version();
    v += " (git ";
    v += git_hash();
    v += ", ";
    v += build_type();
    v += ", ";
    v += compiler();
    v += ", PETSc ";
    v += have_petsc() ? "on" : "off";
    return v + ")";
  });
  talus.get_option("--version")->description("version and git hash");
  talus.require_subcommand(0, 1);
  add_scene_commands(talus, chosen, command_line);
  add_analyse_command(talus, chosen);
  add_solve_command(talus, chosen);
  add_document_commands(talus, chosen);
  for (CLI::App* c : talus.get_subcommands({})) c->formatter(talus.get_formatter());

  std::string footer = "usage:\n";
  for (CLI::App* c : visible_commands(talus)) footer += "  " + synopsis(*c) + "\n";
  footer +=
      "  talus COMMAND --help    the command's options and their defaults\n"
      "\n"
      "exit status: 0 success, 2 bad input, 1 run-time failure (also an output folder in use "
      "by another run)\n"
      "documentation: docs/input.md (scene keys), docs/output.md (file layout), man "
      "docs/talus.1";
  talus.footer(footer);
}

// ---- manual page -----------------------------------------------------------------------------

namespace {

/// Text for roff: backslashes and hyphens escaped, no line starting with a control character.
std::string roff(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\\')
      out += "\\e";
    else if (c == '-')
      out += "\\-";
    else
      out += c;
  }
  if (!out.empty() && (out[0] == '.' || out[0] == '\'')) out = "\\&" + out;
  return out;
}

}  // namespace

void write_man_page(CLI::App& talus, std::ostream& out) {
  out << ".\\\" The manual page of talus, written by `talus man` from its command-line\n"
         ".\\\" definitions (src/app/cli.cpp); a test fails when docs/talus.1 is not its output.\n"
      << ".TH TALUS 1 \"\" \"talus " << version() << "\" \"talus manual\"\n"
      << ".SH NAME\n"
      << "talus \\- "
      << roff(talus.get_description().substr(talus.get_description().find("- ") + 2))
      << "\n.SH SYNOPSIS\n";
  for (CLI::App* c : visible_commands(talus)) out << ".br\n" << roff(synopsis(*c)) << "\n";
  out << ".br\ntalus \\-\\-help | \\-\\-version\n"
      << ".SH DESCRIPTION\n"
      << "Each command reads its options after its name; an option's value follows it "
         "(\\fB\\-\\-output DIR\\fR) or an equals sign (\\fB\\-\\-output=DIR\\fR). "
         "\\fBtalus COMMAND \\-\\-help\\fR lists a command's options with their defaults. "
         "The commands that compute are run under \\fBmpiexec\\fR for several ranks; "
         "\\-\\-help, \\-\\-version and a bad command line do not start MPI.\n"
      << ".SH COMMANDS\n";
  for (CLI::App* c : visible_commands(talus)) {
    out << ".SS \"" << roff(synopsis(*c)) << "\"\n" << roff(c->get_description()) << "\n";
    if (!c->get_aliases().empty())
      out << ".PP\nAlso spelled \\fB" << roff(join(c->get_aliases(), ", ")) << "\\fR.\n";
    std::vector<CLI::Option*> options = visible_options(*c);
    std::stable_partition(options.begin(), options.end(),
                          [](const CLI::Option* o) { return o->get_positional(); });
    for (CLI::Option* o : options) {
      out << ".TP\n\\fB" << roff(option_names(o)) << "\\fR";
      if (!o->get_positional() && o->get_type_size() != 0)
        out << " \\fI" << roff(o->get_type_name()) << "\\fR";
      out << "\n" << roff(o->get_description());
      if (o->get_type_size() != 0 && !o->get_default_str().empty())
        out << " (default: " << roff(o->get_default_str()) << ")";
      out << "\n";
    }
    if (!c->get_footer().empty()) out << ".PP\n" << roff(c->get_footer()) << "\n";
  }
  out << ".SH EXIT STATUS\n0 success, 2 bad input (scene, options, files), 1 run-time failure "
         "(also an output folder in use by another talus run: its lock file <name>.h5.lock).\n"
      << ".SH SEE ALSO\n"
      << "docs/input.md (scene keys), docs/output.md (file layout), README.md\n";
}

// ---- bash completion -------------------------------------------------------------------------

void write_bash_completion(CLI::App& talus, std::ostream& out) {
  std::vector<std::string> commands;
  for (CLI::App* c : visible_commands(talus)) {
    commands.push_back(c->get_name());
    for (const auto& a : c->get_aliases()) commands.push_back(a);
  }
  out << "# bash completion of talus, written by `talus completion bash` from its command-line\n"
         "# definitions (src/app/cli.cpp). Load it with: source <(talus completion bash)\n"
         "_talus() {\n"
         "  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]} cmd= i\n"
         "  for ((i = 1; i < COMP_CWORD; i++)); do\n"
         "    case ${COMP_WORDS[i]} in\n"
         "      "
      << join(commands, "|")
      << ") cmd=${COMP_WORDS[i]}; break ;;\n"
         "    esac\n"
         "  done\n"
         "  local opts= valued= ext=\n"
         "  case $cmd in\n"
         "    '') COMPREPLY=($(compgen -W '"
      << join(commands, " ") << " --help --version' -- \"$cur\")); return ;;\n";
  for (CLI::App* c : visible_commands(talus)) {
    std::vector<std::string> names{c->get_name()};
    for (const auto& a : c->get_aliases()) names.push_back(a);
    std::vector<std::string> opts, valued, positional_words;
    std::string ext, cases;
    for (CLI::Option* o : visible_options(*c)) {
      const std::vector<std::string> words = choice_words(o);
      if (o->get_positional()) {
        const std::string type = o->get_name(true);
        if (!words.empty())
          positional_words.insert(positional_words.end(), words.begin(), words.end());
        else if (type.find('.') != std::string::npos)
          ext = type.substr(type.rfind('.') + 1);
        continue;
      }
      std::vector<std::string> flags;
      for (const auto& s : o->get_snames()) flags.push_back("-" + s);
      for (const auto& l : o->get_lnames()) flags.push_back("--" + l);
      opts.insert(opts.end(), flags.begin(), flags.end());
      if (o->get_type_size() == 0) continue;
      valued.insert(valued.end(), flags.begin(), flags.end());
      if (!words.empty())
        cases += "        " + join(flags, "|") + ") COMPREPLY=($(compgen -W '" + join(words, " ") +
                 "' -- \"$cur\")); return ;;\n";
    }
    out << "    " << join(names, "|") << ")\n"
        << "      opts='" << join(opts, " ") << "'\n"
        << "      valued='" << join(valued, " ") << "'\n"
        << "      ext='" << ext << "'\n";
    if (!cases.empty()) out << "      case $prev in\n" << cases << "      esac\n";
    if (!positional_words.empty())
      out << "      if [[ $cur != -* ]]; then COMPREPLY=($(compgen -W '"
          << join(positional_words, " ") << "' -- \"$cur\")); return; fi\n";
    out << "      ;;\n";
  }
  out << "  esac\n"
         "  if [[ \" $valued \" == *\" $prev \"* ]]; then\n"
         "    COMPREPLY=($(compgen -f -- \"$cur\")); return\n"
         "  fi\n"
         "  if [[ $cur == -* ]]; then\n"
         "    COMPREPLY=($(compgen -W \"$opts\" -- \"$cur\")); return\n"
         "  fi\n"
         "  if [ -n \"$ext\" ]; then\n"
         "    COMPREPLY=($(compgen -f -X \"!*.$ext\" -- \"$cur\") $(compgen -d -- \"$cur\"))\n"
         "  else\n"
         "    COMPREPLY=($(compgen -f -- \"$cur\"))\n"
         "  fi\n"
         "}\n"
         "complete -o filenames -F _talus talus\n";
}

}  // namespace talus::app
