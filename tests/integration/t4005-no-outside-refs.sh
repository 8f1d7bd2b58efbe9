#!/bin/sh
# t4005: nothing in the repository refers to a file outside it: no path
# into the team's shared notes or the workplace's directories, and no
# name of the outside PVM notes (ours live in common/pvm-notes.md), in
# any tracked file, code, docs or comments.  The patterns are assembled
# from pieces so that this file does not name them itself.
. "$(dirname "$0")/../lib.sh"
command -v git >/dev/null || skip_all "git not installed"
git -C "$TOP" rev-parse --git-dir >/dev/null 2>&1 || skip_all "$TOP is not a git checkout"
up='\.\.'; sh_='shared'; wk='work'; pv='PVM'
pat="$up/$sh_|/$wk/|$pv\\.md"
hits=$(git -C "$TOP" grep -n -I -E "$pat" -- . || true)
[ -z "$hits" ] || fail "references outside the repository: $hits"
say "$(git -C "$TOP" ls-files | wc -l) tracked files, no reference outside the repository"
