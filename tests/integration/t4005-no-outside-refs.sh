#!/bin/sh
# t4005: nothing in the repository refers to a file outside it: no
# '../shared' or '/work/' paths and no 'PVM.md' (the notes that now live
# in common/pvm-notes.md) in any tracked file, code, docs or comments.
. "$(dirname "$0")/../lib.sh"
command -v git >/dev/null || skip_all "git not installed"
git -C "$TOP" rev-parse --git-dir >/dev/null 2>&1 || skip_all "$TOP is not a git checkout"
me=tests/integration/$(basename "$0")
hits=$(git -C "$TOP" grep -n -I -E '\.\./shared|/work/|PVM\.md' -- . ":!$me" || true)
[ -z "$hits" ] || fail "references outside the repository: $hits"
say "$(git -C "$TOP" ls-files | wc -l) tracked files, no reference outside the repository"
