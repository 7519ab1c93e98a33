# shellcheck shell=bash
# Helpers sourced by the shear-study scripts (task.sh, prepare.sbatch, collect.sh, submit.sh,
# run_local.sh). Not a program: `source jobs/shear_study/common.sh`.
#
# A copy of jobs/biaxial_study/common.sh, not a `source` of it: that file's summary-name lookup
# reads the [biaxial] table (talus's [shear] table has its own `summary` key) and its log tag
# defaults to [biaxial_study]. The other helpers are the same; fix a bug in both files.

# log MESSAGE...: one time-stamped line on stderr, prefixed with $LOG_TAG.
log() {
  printf '%s %s %s\n' "$(date '+%Y-%m-%dT%H:%M:%S%z')" "${LOG_TAG:-[shear_study]}" "$*" >&2
}

# set_log_tag TAG: the prefix of the following log lines.
set_log_tag() {
  LOG_TAG=$1
}

# die STATUS MESSAGE...: log an error and exit with STATUS.
die() {
  local status=$1
  shift
  log "error: $*"
  exit "$status"
}

# toml_string FILE SECTION KEY: prints the string value of KEY in the table [SECTION] of the
# TOML file FILE (basic "..." or literal '...' string on one line), or nothing if absent.
# Enough for the scene keys read here (sample.file, output.file, shear.summary); talus
# itself remains the reference reader.
toml_string() {
  awk -v want="[$2]" -v key="$3" '
    /^[[:space:]]*\[/ {
      sec = $0; sub(/#.*/, "", sec); gsub(/[[:space:]]/, "", sec)
      in_sec = (sec == want); next
    }
    in_sec {
      line = $0; sub(/^[[:space:]]*/, "", line)
      if (index(line, key) != 1) next
      rest = substr(line, length(key) + 1)
      if (rest !~ /^[[:space:]]*=/) next
      sub(/^[[:space:]]*=[[:space:]]*/, "", rest)
      q = substr(rest, 1, 1)
      if (q != "\"" && q != "\047") next
      rest = substr(rest, 2); i = index(rest, q)
      if (i > 0) { print substr(rest, 1, i - 1); exit }
    }' "$1"
}

# scene_sample FILE: the prepared sample named by the scene ([sample] file).
scene_sample() {
  toml_string "$1" sample file
}

# scene_summary_name FILE: the file name of the run summary talus writes for the scene:
# [shear] summary if set, else <stem of [output] file (default talus.h5)>.summary.json
# (shear.summary.json for input/shear.toml).
scene_summary_name() {
  local name out
  name=$(toml_string "$1" shear summary)
  if [[ -n "$name" ]]; then
    printf '%s\n' "$name"
    return
  fi
  out=$(toml_string "$1" output file)
  out=${out:-talus.h5}
  out=${out##*/}
  printf '%s.summary.json\n' "${out%.*}"
}

# summary_completed FILE: true (status 0) if the summary JSON FILE says "completed": true.
summary_completed() {
  [[ -f "$1" ]] && grep -Eq '"completed"[[:space:]]*:[[:space:]]*true' "$1"
}

# shell_join WORD...: the words as one command line that a shell reads back as the same
# words (quoted with printf %q only where needed).
shell_join() {
  local w q out=""
  for w in "$@"; do
    if [[ $w =~ ^[A-Za-z0-9_./=:%@,+-]+$ ]]; then
      q=$w
    else
      printf -v q '%q' "$w"
    fi
    out+="${out:+ }$q"
  done
  printf '%s\n' "$out"
}
