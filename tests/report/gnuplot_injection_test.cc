// gnuplot gets no user byte unquoted (hardening issue, item 1): GnuplotString denotes exactly its
// argument in real gnuplot whatever it holds, and no backquote, macro or special file name in it
// is acted on; RunGnuplot renames only complete figures; and every drawing subcommand draws into
// an --out directory whose name holds shell and gnuplot syntax, with nothing run from it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "adaptune/report/output.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::CiProfile;
using testing::PaperConfigPath;
using testing::ReadText;
using testing::RunArgv;
using testing::RunProgram;
using testing::TempDir;

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// Runs gnuplot on `script` (a file in `cwd`, gnuplot started there without a shell).
testing::CliResult Gnuplot(const std::string& cwd, const std::string& script) {
  WriteBytes(cwd + "/script.gp", script);
  return RunProgram({"gnuplot", "script.gp"}, cwd);
}

// Every file under `root` (recursively) whose name starts with PWNED.
std::vector<std::string> Sentinels(const fs::path& root) {
  std::vector<std::string> found;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->path().filename().string().rfind("PWNED", 0) == 0) found.push_back(it->path());
  return found;
}

// Files directly in `dir` whose name starts with PWNED (the test's own working directory and the
// system temp directory, where a command run from the wrong place would leave its file).
std::vector<std::string> SentinelsIn(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind("PWNED", 0) == 0) found.push_back(e.path());
  return found;
}

// The strings GnuplotString must carry through gnuplot: quotes, backslashes, newlines, carriage
// returns, backquoted commands, $(...), macros of a defined variable, ';', '#', spaces, UTF-8
// and bytes that are not UTF-8, and every byte 1..255 on its own.
std::vector<std::string> AwkwardStrings() {
  std::vector<std::string> v = {"",
                                "plain",
                                "'",
                                "''",
                                "it's",
                                "\"",
                                "a\"b'c",
                                "\\",
                                "ends in a backslash\\",
                                "\\'",
                                "\\n is not a newline",
                                "\n",
                                "\n\n",
                                "two\nlines",
                                "\nleading and trailing\n",
                                "'\n'",
                                "cr\r",
                                "\r\n",
                                "`touch PWNED_backquote`",
                                "'`touch PWNED_quote_backquote`'",
                                "\"`touch PWNED_dquote_backquote`\"",
                                "$(touch PWNED_dollar)",
                                "@x",
                                "'@x'",
                                "\"@x\"",
                                "a;b # c ; print 'injected'",
                                "'; print 'injected'; x='",
                                "  spaces  ",
                                "Z_α λ η ünïcödé",
                                std::string("\xff\xfe\x80 not utf-8"),
                                "%F %B %s %d {braces} ^_ &",
                                "unbalanced { brace",
                                "}",
                                "'''a",
                                "a''''b",
                                "x''''",
                                "it's @x",
                                "a\"b @x",
                                "trailing continuation \\\n"};
  for (int b = 1; b < 256; ++b) v.push_back("<" + std::string(1, static_cast<char>(b)) + ">");
  std::string all;
  for (int b = 1; b < 256; ++b) all += static_cast<char>(b);
  v.push_back(all);
  return v;
}

TEST(GnuplotString, EveryStringRoundTripsThroughGnuplotByteForByte) {
  TempDir dir("gnuplot-string");
  const std::vector<std::string> strings = AwkwardStrings();
  // A defined macro x: had @x been expanded anywhere, the output would show MACRO.
  std::string script = "x = 'MACRO'\nset print " + GnuplotFile("printed.txt") + "\n";
  std::string expect;
  for (const auto& s : strings) {
    script += "print " + GnuplotString(s) + "\n";
    expect += s + "\n";
  }
  script += "print 'END'\n";
  expect += "END\n";
  const auto r = Gnuplot(dir.str(), script);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string got = ReadBytes(dir / "printed.txt");
  EXPECT_TRUE(got == expect)
      << "gnuplot printed something else; first difference at byte "
      << std::mismatch(got.begin(), got.end(), expect.begin(), expect.end()).first - got.begin();
  // Each named string also on its own, so that one cannot hide another's failure (the single
  // bytes are in the run above).
  for (const auto& s : strings) {
    if (s.size() == 3 && s.front() == '<' && s.back() == '>') continue;
    const auto one = Gnuplot(dir.str(), "x = 'MACRO'\nset print 'one.txt'\nprint " +
                                            GnuplotString(s) + "\nprint 'END'\n");
    ASSERT_EQ(one.exit_code, 0) << GnuplotString(s) << "\n" << one.output;
    EXPECT_TRUE(ReadBytes(dir / "one.txt") == s + "\nEND\n") << GnuplotString(s);
  }
  EXPECT_EQ(Sentinels(dir.str()), std::vector<std::string>{});
}

TEST(GnuplotString, SingleQuotedRunsAndOctalEscapesConcatenated) {
  EXPECT_EQ(GnuplotString("plain /path/x.csv"), "'plain /path/x.csv'");
  EXPECT_EQ(GnuplotString("Z_α \\_ {x} ; # $(y) %F"), "'Z_α \\_ {x} ; # $(y) %F'");
  EXPECT_EQ(GnuplotString(""), "''");
  EXPECT_EQ(GnuplotString("it's"), "'it'.\"\\047\".'s'");
  EXPECT_EQ(GnuplotString("a\nb"), "'a'.\"\\012\".'b'");
  EXPECT_EQ(GnuplotString("''"), "\"\\047\\047\"");
  EXPECT_EQ(GnuplotString("`x`@\"\r"), "\"\\140\".'x'.\"\\140\\100\\042\\015\"");
  // No quote, backquote or @ of the string appears in the literal.
  const std::string lit = GnuplotString("a'b\"c`d@e");
  EXPECT_EQ(lit.find('`'), std::string::npos) << lit;
  EXPECT_EQ(lit.find('@'), std::string::npos) << lit;
  EXPECT_THROW(GnuplotString(std::string("a\0b", 3)), std::invalid_argument);
  EXPECT_EQ(GnuplotFile("/abs/out.svg"), "'/abs/out.svg'");
  EXPECT_EQ(GnuplotFile("rel/out.svg"), "'./rel/out.svg'");
  EXPECT_EQ(GnuplotFile("<cmd"), "'./<cmd'");
  EXPECT_THROW(GnuplotFile(""), std::invalid_argument);
}

// gnuplot's special file names: '<cmd' runs a shell command and reads it, '|cmd' writes to a
// shell command, '-' is standard input, '+' and '++' are pseudo-files, '$d' is a datablock, '~/'
// the home directory. Through GnuplotFile each is the file of that name.
TEST(GnuplotFile, SpecialFileNamesAreOrdinaryFiles) {
  TempDir dir("gnuplot-file");
  const std::vector<std::string> names = {
      "<touch PWNED_lt", "-", "+", "++", "$d", "~/data", "|touch PWNED_bar", " <touch PWNED_space"};
  fs::create_directories(dir / "~");
  std::string script = "$d << EOD\n7\nEOD\nset print 'records.txt'\n";
  std::string expect;
  for (const auto& n : names) {
    WriteBytes(dir / n, "1\n2\n3\n");
    script += "stats " + GnuplotFile(n) + " using 1 nooutput\nprint STATS_records\n";
    expect += "3\n";
  }
  script += "set terminal svg\nset output " + GnuplotFile("|touch PWNED_out.svg") +
            "\nplot x\nset output\n";
  const auto r = Gnuplot(dir.str(), script);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadBytes(dir / "records.txt"), expect);
  EXPECT_EQ(FigureDefect(dir / "|touch PWNED_out.svg"), "");
  // No command ran (the files named "|touch PWNED..." start with '|', not PWNED).
  EXPECT_EQ(Sentinels(dir.str()), std::vector<std::string>{});
}

// Two small real figures drawn through RunGnuplot (both complete, so renamed into place).
void DrawSmallFigures(const std::string& dir, const std::string& svg, const std::string& png) {
  RunGnuplot("set terminal svg size 300,200\nset output " + GnuplotFile(svg + ".tmp") +
                 "\nplot sin(x)\nset output\nset terminal pngcairo size 300,200\nset output " +
                 GnuplotFile(png + ".tmp") + "\nplot cos(x)\nset output\n",
             dir, {svg, png});
}

TEST(FigureDefect, CompleteFiguresPassTruncatedOnesAreRefused) {
  TempDir dir("figure-defect");
  const std::string svg = dir / "f.svg", png = dir / "f.png";
  DrawSmallFigures(dir.str(), svg, png);
  EXPECT_EQ(FigureDefect(svg), "");
  EXPECT_EQ(FigureDefect(png), "");
  const std::string s = ReadBytes(svg), p = ReadBytes(png);
  ASSERT_GT(s.size(), 100u);
  ASSERT_GT(p.size(), 100u);
  const auto defect = [&](const std::string& name, const std::string& bytes) {
    WriteBytes(dir / name, bytes);
    return FigureDefect(dir / name);
  };
  // Trailing whitespace after </svg> is fine; a .tmp name is checked as its figure.
  EXPECT_EQ(defect("ws.svg", s + " \n\t\r\n"), "");
  EXPECT_EQ(defect("x.svg.tmp", s), "");
  EXPECT_EQ(defect("x.png.tmp", p), "");
  EXPECT_NE(defect("half.svg", s.substr(0, s.size() / 2)), "");
  EXPECT_NE(defect("cut.svg", s.substr(0, s.rfind("</svg>") + 5)), "");
  EXPECT_NE(defect("text.svg", "</svg>\n"), "");
  EXPECT_NE(defect("empty.svg", ""), "");
  EXPECT_NE(defect("half.png", p.substr(0, p.size() / 2)), "");
  EXPECT_NE(defect("cut.png", p.substr(0, p.size() - 1)), "");
  EXPECT_NE(defect("trailing.png", p + "x"), "");
  EXPECT_NE(defect("nosig.png", "X" + p.substr(1)), "");
  EXPECT_NE(defect("empty.png", ""), "");
  EXPECT_NE(defect("svg-as.png", s), "");
  EXPECT_NE(defect("png-as.svg", p), "");
  EXPECT_NE(defect("x.svg.tmp", s.substr(0, s.size() - 10)), "");
  EXPECT_NE(FigureDefect(dir / "missing.svg"), "");
  EXPECT_NE(defect("figure.pdf", s), "");
}

// Nothing but the final figures and what was there before is left in `dir`.
void ExpectNoTemporaries(const std::string& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    EXPECT_FALSE(n.size() > 4 && n.substr(n.size() - 4) == ".tmp") << "left: " << n;
    EXPECT_NE(n.rfind(".plot-", 0), 0u) << "left: " << n;
  }
}

TEST(RunGnuplot, AnIncompleteFigureIsNotRenamedAndNamed) {
  TempDir dir("rungnuplot");
  const std::string svg = dir / "f.svg", png = dir / "f.png";
  // gnuplot exits 0 but the "figure" is a truncated SVG / not a PNG.
  for (const auto& [fig, text] : std::vector<std::pair<std::string, std::string>>{
           {svg, "<?xml version='1.0'?>\n<svg>"}, {png, "not a png"}}) {
    try {
      RunGnuplot("set print " + GnuplotFile(fig + ".tmp") + "\nprint " + GnuplotString(text) + "\n",
                 dir.str(), {fig});
      ADD_FAILURE() << "an incomplete " << fig << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(fig), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("completely"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(fig));
    ExpectNoTemporaries(dir.str());
  }
  // A figure the script does not write is refused, even with a complete stale temporary.
  DrawSmallFigures(dir.str(), svg, png);
  fs::copy_file(svg, svg + ".tmp");
  fs::remove(svg);
  EXPECT_THROW(RunGnuplot("print 1\n", dir.str(), {svg}), std::runtime_error);
  EXPECT_FALSE(fs::exists(svg));
  ExpectNoTemporaries(dir.str());
  // gnuplot failing: the message names the figures and gnuplot's complaint.
  try {
    RunGnuplot("set terminal svg\nset output " + GnuplotFile(svg + ".tmp") + "\nplot nosuchfn(x)\n",
               dir.str(), {svg});
    ADD_FAILURE() << "a failing gnuplot was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exited with status"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(svg), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nosuchfn"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(svg));
  ExpectNoTemporaries(dir.str());
}

// --- every drawing subcommand into a hostile --out ---------------------------------------------

// A directory name with shell and gnuplot syntax: quotes, ';', command substitution of both
// kinds, a macro, a space and a newline.
const std::string kHostile = "a;b'c\"d $(touch PWNED1) `touch PWNED2` @x\nz";

struct Drawing {
  std::vector<std::string> args;     // without --config and --out
  std::vector<std::string> figures;  // expected in --out
};

std::vector<Drawing> Drawings() {
  const std::string pop = CiProfile() ? "4" : "6";
  return {
      {{"simulate", "--controller", "mrac", "--horizon", "2", "--plot"}, {"timeseries.png"}},
      {{"map", "--controllers", "baseline,l1", "--axis", "plant.lambda=0.5,1", "--quiet"},
       {"metrics.png", "metrics.svg"}},
      {{"map", "--controllers", "baseline,l1", "--axis", "plant.Ma=-1:0.5:2", "--axis",
        "plant.Mq=-1.5:0:2", "--quiet"},
       {"levels_baseline.png", "levels_baseline.svg", "levels_l1.png", "levels_l1.svg"}},
      {{"tdm", "--controller", "baseline", "--check", "--strip", "0:0.1:3"},
       {"strip.png", "strip.svg"}},
      {{"tune", "--controller", "l1", "--population", pop, "--max-generations", "1", "--seed", "9",
        "--threads", "2", "--quiet", "--plot"},
       {"convergence.png"}},
      {{"frf", "--controllers", "desired,baseline", "--threads", "2"},
       {"fig10_chirp_response.png", "fig10_chirp_response.svg", "fig11_muad_deviation.png",
        "fig11_muad_deviation.svg"}},
      {{"margins", "--controller", "desired", "--plot"}, {"bode.png"}},
  };
}

// Runs `d` with --out `out` (relative to `cwd` unless absolute) in the working directory `cwd`.
void ExpectDrawn(const Drawing& d, const std::string& cwd, const std::string& out) {
  std::vector<std::string> args = d.args;
  args.insert(args.end(), {"--config", PaperConfigPath(), "--out=" + out});
  std::string what;
  for (const auto& a : d.args) what += a + " ";
  const auto r = RunArgv(args, cwd);
  ASSERT_EQ(r.exit_code, 0) << what << "\n" << r.output;
  const fs::path dir = fs::path(out).is_absolute() ? fs::path(out) : fs::path(cwd) / out;
  for (const auto& f : d.figures) {
    EXPECT_TRUE(fs::exists(dir / f)) << what << f;
    EXPECT_EQ(FigureDefect(dir / f), "") << what << f;
  }
  ExpectNoTemporaries(dir);
}

class HostileOut : public ::testing::Test {
 protected:
  void TearDown() override {
    // No command ran: no sentinel anywhere under the scratch directory (the cwd of the runs, the
    // output directories), in the test's own working directory or in the temp directory.
    EXPECT_EQ(Sentinels(tmp_.str()), std::vector<std::string>{});
    EXPECT_EQ(SentinelsIn(fs::current_path()), std::vector<std::string>{});
    EXPECT_EQ(SentinelsIn(fs::temp_directory_path()), std::vector<std::string>{});
  }
  std::string Cwd() const {
    fs::create_directories(tmp_ / "cwd");
    return tmp_ / "cwd";
  }
  TempDir tmp_{"hostile-out"};
};

TEST_F(HostileOut, EveryDrawingSubcommandDrawsCompleteFiguresAndRunsNothing) {
  const std::vector<Drawing> drawings = Drawings();
  for (size_t i = 0; i < drawings.size(); ++i)
    ExpectDrawn(drawings[i], Cwd(), tmp_ / (std::to_string(i) + kHostile));
  // The figures are those of a plain name, byte for byte (simulate and tdm: PNG and SVG).
  for (size_t i : {0, 3}) {
    const std::string plain = tmp_ / ("plain" + std::to_string(i));
    ExpectDrawn(drawings[i], Cwd(), plain);
    for (const auto& f : drawings[i].figures)
      EXPECT_TRUE(ReadBytes(plain + "/" + f) ==
                  ReadBytes(tmp_ / (std::to_string(i) + kHostile) + "/" + f))
          << f;
  }
}

// Relative --out names that begin like gnuplot's special file names ('<cmd' reads a shell
// command, '|cmd' writes to one) or like an option of gnuplot's own command line.
TEST_F(HostileOut, RelativeOutNamesThatLookLikeGnuplotCommandsOrOptions) {
  const std::vector<Drawing> drawings = Drawings();
  const Drawing& simulate = drawings[0];  // reads a CSV and writes a PNG
  const Drawing& tdm = drawings[3];       // writes a PNG and an SVG
  for (const std::string out :
       {"<touch PWNED3;x", "|touch PWNED4;x", "-e", "-persist", "~", "+", "$x"}) {
    ExpectDrawn(simulate, Cwd(), out);
    ExpectDrawn(tdm, Cwd(), out + "-tdm");
  }
}

// The rerun commands a result carries are pasted into a shell: ShellQuote denotes exactly its
// argument there, whatever it holds.
TEST(ShellQuote, EveryStringIsOneShellWordOfTheSameBytes) {
  TempDir dir("shell-quote");
  std::string all;
  for (int c = 1; c < 256; ++c) all += static_cast<char>(c);
  for (const std::string& s :
       {std::string("plain/path-1.json"), std::string(""), std::string("a b"), std::string("'"),
        std::string("''"), std::string("it's"), kHostile, std::string("$HOME"), all}) {
    const auto r = RunProgram({"sh", "-c", "printf %s " + ShellQuote(s) + " > out.bin"}, dir.str());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_TRUE(ReadBytes(dir / "out.bin") == s) << ShellQuote(s);
  }
  EXPECT_EQ(ShellQuote("plain/path-1.json"), "plain/path-1.json");
  EXPECT_EQ(Sentinels(dir.str()), std::vector<std::string>{});
}

// montecarlo's rerun commands, pasted into a shell from an --out whose name holds shell syntax,
// name that directory's config.json and run nothing else.
TEST_F(HostileOut, MonteCarloRerunCommandsQuoteTheirPaths) {
  const std::string out = tmp_ / ("mc" + kHostile);
  const auto r = RunArgv({"montecarlo", "--config", PaperConfigPath(), "--controllers", "baseline",
                          "--samples", "2", "--threads", "1", "--quiet", "--no-plot", "--out", out},
                         Cwd());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json s = ReadJsonFile(out + "/summary.json");
  const std::string worst =
      s["controllers"]["baseline"]["worst"]["overshoot"][0]["rerun"].get<std::string>();
  for (std::string c : {s["rerun_sample"].get<std::string>(), worst}) {
    // The words as a shell splits them, "adaptune" replaced by a printer of its arguments and
    // the placeholders <k> and <dir> by values.
    c.replace(0, c.find(' '), "printf '%s\\0'");
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"<k>", "0"}, {"<dir>", "d"}})
      if (c.find(from) != std::string::npos) c.replace(c.find(from), from.size(), to);
    const auto p = RunProgram({"sh", "-c", c + " > words.bin"}, Cwd());
    ASSERT_EQ(p.exit_code, 0) << c << "\n" << p.output;
    const std::string words = ReadBytes(Cwd() + "/words.bin");
    EXPECT_NE(
        words.find(std::string("\0--config\0", 10) + out + "/config.json" + std::string("\0", 1)),
        std::string::npos)
        << c;
  }
}

}  // namespace
}  // namespace adaptune
