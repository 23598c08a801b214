#include "command_error.h"

#include <unistd.h>

#include <sys/stat.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "error.h"
#include "input.h"
#include "memory.h"
#include "variable.h"

#include "parse.h"

using namespace LAMMPS_NS;

namespace {

bool is_readable_file(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, R_OK) == 0;
}

bool is_writable_dir(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISDIR(st.st_mode) && access(path, W_OK | X_OK) == 0;
}

// is `value` one of the blank-separated words of `words`?
bool is_one_of(const char *value, const char *words) {
  std::istringstream in(words);
  std::string w;
  while (in >> w)
    if (w == value) return true;
  return false;
}

// the last line of `path` that is not empty, trimmed ("" when none or unreadable)
std::string last_line(const char *path) {
  FILE *f = std::fopen(path, "r");
  if (!f) return "";
  std::string line, last;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, f)) {
    line += buf;
    if (!line.empty() && line.back() == '\n') {
      const size_t a = line.find_first_not_of(" \t\r\n"), b = line.find_last_not_of(" \t\r\n");
      if (a != std::string::npos) last = line.substr(a, b - a + 1);
      line.clear();
    }
  }
  std::fclose(f);
  // a last line without its newline was cut short: it does not count
  return last;
}

bool has_blank(const std::string &s) {
  for (char c : s)
    if (std::isspace(static_cast<unsigned char>(c))) return true;
  return false;
}

// "%g" of a bound as written in the rule ("0.2", "1e-3")
struct Bound {
  std::string text;
  double value = 0.0;
};

// One rule of `error unless_numbers`: [LO< | LO<=] NAME[:int] [>X | >=X | <X | <=X | =A|B|...]
struct Rule {
  std::string name, text;
  bool integer = false;
  bool has_lo = false, lo_strict = false, has_hi = false, hi_strict = false;
  Bound lo, hi;
  std::vector<Bound> choices;
};

bool is_name_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

Bound bound_of(const std::string &text, const std::string &rule) {
  Bound b{text, 0.0};
  if (!intruder::parse_double(text.c_str(), &b.value))
    throw intruder::ParseError("error unless_numbers: the bound '" + text + "' of the rule '" + rule +
                               "' is not a number");
  return b;
}

Rule parse_rule(const std::string &text) {
  Rule r;
  r.text = text;
  // LO< or LO<= before the name: the rule starts with a number
  size_t name_start = 0;
  const char c0 = text.empty() ? '\0' : text[0];
  if (std::isdigit(static_cast<unsigned char>(c0)) || c0 == '.' || c0 == '-' || c0 == '+') {
    const size_t lt = text.find('<');
    if (lt == std::string::npos)
      throw intruder::ParseError("error unless_numbers: cannot read the rule '" + text + "'");
    r.has_lo = true;
    r.lo = bound_of(text.substr(0, lt), text);
    name_start = lt + 1;
    if (name_start < text.size() && text[name_start] == '=') ++name_start;
    else r.lo_strict = true;
  }
  size_t i = name_start;
  while (i < text.size() && is_name_char(text[i])) ++i;
  r.name = text.substr(name_start, i - name_start);
  if (r.name.empty() || std::isdigit(static_cast<unsigned char>(r.name[0])))
    throw intruder::ParseError("error unless_numbers: no variable name in the rule '" + text + "'");
  if (text.compare(i, 4, ":int") == 0) {
    r.integer = true;
    i += 4;
  }
  if (i == text.size()) return r;
  const std::string rest = text.substr(i);
  if (rest[0] == '=') {
    std::istringstream in(rest.substr(1));
    std::string word;
    while (std::getline(in, word, '|')) r.choices.push_back(bound_of(word, text));
    return r;
  }
  if (r.has_lo && rest[0] != '<')
    throw intruder::ParseError("error unless_numbers: the rule '" + text + "' mixes < and >");
  bool strict = true;
  size_t at = 1;
  if (rest.size() > 1 && rest[1] == '=') {
    strict = false;
    at = 2;
  }
  const Bound b = bound_of(rest.substr(at), text);
  if (rest[0] == '<') {
    r.has_hi = true;
    r.hi = b;
    r.hi_strict = strict;
  } else if (rest[0] == '>') {
    r.has_lo = true;
    r.lo = b;
    r.lo_strict = strict;
  } else {
    throw intruder::ParseError("error unless_numbers: cannot read the rule '" + text + "'");
  }
  return r;
}

// "" when `value` meets the rule, else what it must be ("must be > 0")
std::string violation(const Rule &r, const char *value) {
  double v = 0.0;
  if (!intruder::parse_double(value, &v))
    return "is not a number: a finite decimal number is expected (e.g. 1000, 0.25 or 1e-3)";
  if (intruder::is_subnormal(v))
    return "is below the smallest normal double (2.2e-308): no physical input is that small";
  std::string need;
  auto add = [&need](const std::string &s) { need += (need.empty() ? "" : " and ") + s; };
  bool ok = true;
  if (r.integer) {
    add("a whole number");
    ok = ok && v == std::floor(v);
  }
  if (r.has_lo) {
    add(std::string(r.lo_strict ? "> " : ">= ") + r.lo.text);
    ok = ok && (r.lo_strict ? v > r.lo.value : v >= r.lo.value);
  }
  if (r.has_hi) {
    add(std::string(r.hi_strict ? "< " : "<= ") + r.hi.text);
    ok = ok && (r.hi_strict ? v < r.hi.value : v <= r.hi.value);
  }
  if (!r.choices.empty()) {
    std::string list;
    bool found = false;
    for (size_t i = 0; i < r.choices.size(); i++) {
      list += (i == 0 ? "" : (i + 1 == r.choices.size() ? " or " : ", ")) + r.choices[i].text;
      found = found || v == r.choices[i].value;
    }
    add(list);
    ok = ok && found;
  }
  return ok ? "" : "must be " + need;
}

}  // namespace

std::string CommandError::substituted(const char *text) {
  // variables in a quoted argument are substituted here, as print does (this LIGGGHTS
  // substitutes none inside quotes)
  int maxstr = static_cast<int>(strlen(text)) + 1, maxwork = maxstr;
  char *str = static_cast<char *>(memory->smalloc(maxstr, "error:str"));
  char *work = static_cast<char *>(memory->smalloc(maxwork, "error:work"));
  strcpy(str, text);
  input->substitute(str, work, maxstr, maxwork, 0);
  std::string out = str;
  memory->sfree(str);
  memory->sfree(work);
  return out;
}

void CommandError::check_numbers(int narg, char **arg) {
  // error unless_numbers WHERE RULE ...: every rule names a variable; the first that fails stops
  if (narg < 3) error->all(FLERR, "error: usage: error unless_numbers WHERE RULE ... (e.g. error "
                                  "unless_numbers drag.in: K>0 0<dt_frac<=0.2 audit=0|1 chains_every:int>=1)");
  for (int i = 2; i < narg; i++) {
    Rule rule;
    try {
      rule = parse_rule(arg[i]);
    } catch (const intruder::ParseError &e) {
      error->all(FLERR, e.what());
    }
    std::vector<char> name(rule.name.begin(), rule.name.end());
    name.push_back('\0');
    const char *value = input->variable->retrieve(name.data());
    if (value == nullptr) {
      const std::string msg = std::string(arg[1]) + " the variable " + rule.name + " of the rule '" +
                              rule.text + "' is not defined";
      error->all(FLERR, msg.c_str());
    }
    const std::string why = violation(rule, value);
    if (!why.empty()) {
      const std::string msg = std::string(arg[1]) + " " + rule.name + " = " + intruder::quoted(value) +
                              " " + why;
      error->all(FLERR, msg.c_str());
    }
  }
}

void CommandError::command(int narg, char **arg) {
  // error unless_file PATH text ... / unless_dir PATH text ... / unless_in VALUE WORDS text ...
  int first = 0;
  if (narg >= 1 && (strcmp(arg[0], "unless_file") == 0 || strcmp(arg[0], "unless_dir") == 0)) {
    if (narg < 3)
      error->all(FLERR, "error: usage: error unless_file|unless_dir PATH \"message\"");
    // every rank sees the same file system here; rank 0 decides for all
    int ok = 0;
    if (comm_me() == 0)
      ok = strcmp(arg[0], "unless_file") == 0 ? is_readable_file(arg[1]) : is_writable_dir(arg[1]);
    MPI_Bcast(&ok, 1, MPI_INT, 0, world);
    if (ok) return;
    first = 2;
  } else if (narg >= 1 && strcmp(arg[0], "unless_in") == 0) {
    if (narg < 4)
      error->all(FLERR, "error: usage: error unless_in VALUE \"WORD ...\" \"message\"");
    if (is_one_of(arg[1], arg[2])) return;  // the same words on every rank: no broadcast
    first = 3;
  } else if (narg >= 1 && strcmp(arg[0], "unless_ends") == 0) {
    if (narg < 4) error->all(FLERR, "error: usage: error unless_ends PATH \"LAST LINE\" \"message\"");
    int ok = 0;
    if (comm_me() == 0) ok = last_line(arg[1]) == substituted(arg[2]);
    MPI_Bcast(&ok, 1, MPI_INT, 0, world);
    if (ok) return;
    first = 3;
  } else if (narg >= 1 && strcmp(arg[0], "unless_word") == 0) {
    if (narg < 3) error->all(FLERR, "error: usage: error unless_word \"${NAME}\" \"message\"");
    if (!has_blank(substituted(arg[1]))) return;
    first = 2;
  } else if (narg >= 1 && strcmp(arg[0], "unless_numbers") == 0) {
    check_numbers(narg, arg);
    return;
  }

  std::string message;
  for (int i = first; i < narg; i++) message += (i > first ? " " : "") + std::string(arg[i]);
  if (message.empty()) message = "error command without a message";

  message = substituted(message.c_str());
  error->all(FLERR, message.c_str());
}

int CommandError::comm_me() const {
  int me = 0;
  MPI_Comm_rank(world, &me);
  return me;
}
