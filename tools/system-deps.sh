#!/bin/sh
# What `make demo` and `make test` need from the system, checked before the venv exists:
#   bubblewrap >= 0.8 able to create user namespaces (both targets), chromium (test),
#   and a python3 that can make a venv (when the venv is not made yet).
# What is missing is installed with apt-get or dnf when this runs as root or with
# passwordless sudo. Otherwise, or with --check, it prints ONE line on stderr
# (what is missing and the command that installs it) and exits 2. Silent when all is there.
#
# usage: tools/system-deps.sh [--check] demo|test     environment: PYTHON (python3), VENV (.venv)
set -u

BWRAP_MIN_MINOR=8   # bubblewrap 0.8: --disable-userns, --json-status-fd and --size, which the sandbox uses
me=tools/system-deps.sh

install=yes
if [ "${1-}" = --check ]; then install=no; shift; fi
target=${1-}
case $target in
    demo|test) ;;
    *) echo "usage: $me [--check] demo|test" >&2; exit 2 ;;
esac
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}

fail() {
    echo "$me: $*" >&2
    exit 2
}

have() { command -v "$1" >/dev/null 2>&1; }

last_line() {  # the last line of $1 (a command's output, trailing newlines already dropped)
    printf '%s' "${1##*
}"
}

sysctl_is() {  # whether the file $1 of /proc/sys holds $2
    [ -r "$1" ] && read -r value <"$1" && [ "$value" = "$2" ]
}

# --- who may install, and with what
if [ "$(id -u)" = 0 ]; then
    sudo= may=yes
elif have sudo && sudo -n true 2>/dev/null; then
    sudo="sudo -n" may=yes
else
    sudo= may=no
fi
[ "$install" = yes ] || may=no
pm=
if have apt-get; then pm=apt-get; elif have dnf; then pm=dnf; fi
family=$pm   # the package manager named in messages: the one on PATH, else the distribution's
if [ -z "$family" ] && [ -r /etc/os-release ]; then
    case " $(. /etc/os-release; echo "${ID-} ${ID_LIKE-}") " in
        *" debian "*|*" ubuntu "*) family=apt-get ;;
        *" fedora "*|*" rhel "*) family=dnf ;;
    esac
fi

install_command() {  # the command a user types to install the packages "$@"
    s=; [ "$(id -u)" = 0 ] || s="sudo "
    case $family in
        apt-get) echo "\`${s}apt-get update && ${s}apt-get install -y $*\`" ;;
        dnf) echo "\`${s}dnf install -y $*\`" ;;
        *) echo "your system's package manager (Debian/Ubuntu: \`apt-get install $*\`; Fedora: \`dnf install $*\`)" ;;
    esac
}

# --- what is missing: $packages to install, $missing to say
bwrap_version() {  # "0.8.0", or empty
    v=$(bwrap --version 2>/dev/null) || v=
    echo "${v##* }"
}

bwrap_too_old() {  # also when its version cannot be read
    v=$(bwrap_version)
    major=${v%%.*} minor=${v#*.}
    minor=${minor%%.*}
    case $major$minor in ''|*[!0-9]*) return 0 ;; esac
    [ "$major" -eq 0 ] && [ "$minor" -lt "$BWRAP_MIN_MINOR" ]
}

survey() {
    packages= missing=
    if ! have bwrap; then
        packages=bubblewrap missing="bubblewrap (bwrap) is not installed"
    elif bwrap_too_old; then
        packages=bubblewrap missing="bubblewrap $(bwrap_version) (\`bwrap --version\`) is older than 0.$BWRAP_MIN_MINOR"
    fi
    if [ "$target" = test ] && ! have chromium && ! have chromium-browser; then
        packages="$packages chromium" missing="${missing:+$missing, }chromium is not installed"
    fi
    if [ ! -x "$VENV/bin/python" ] && ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
        case $family in dnf) packages="$packages python3" ;; *) packages="$packages python3-venv" ;; esac
        missing="${missing:+$missing, }$PYTHON cannot make a venv (no $PYTHON, or no ensurepip)"
    fi
    packages=${packages# }
}

survey
if [ -n "$packages" ] && [ "$may" = yes ] && [ -n "$pm" ]; then
    echo "$me: installing $packages with $pm ..."
    case $pm in
        apt-get)
            out=$($sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq 2>&1 &&
                  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                      $packages 2>&1) ;;
        dnf) out=$($sudo dnf install -y -q $packages 2>&1) ;;
    esac || fail "$pm could not install $packages ($(last_line "$out")); run $(install_command "$packages")"
    hash -r 2>/dev/null
    survey
fi
if [ -n "$packages" ]; then
    case $missing in
        *"older than"*) fail "$missing, whose flags the sandbox uses (--disable-userns, --json-status-fd, --size);" \
                             "install bubblewrap 0.$BWRAP_MIN_MINOR or newer (Debian 12, Ubuntu 24.04 and later" \
                             "ship it) or build it from https://github.com/containers/bubblewrap" ;;
    esac
    why=; [ "$install" = yes ] && [ "$may" = no ] && why=" (installing needs root or passwordless sudo)"
    fail "$missing$why; install with $(install_command "$packages")"
fi

# --- bubblewrap must be able to make the sandbox's user namespace
if ! err=$(bwrap --unshare-user --disable-userns --ro-bind / / true 2>&1); then
    if sysctl_is /proc/sys/kernel/unprivileged_userns_clone 0; then
        fix="\`sysctl -w kernel.unprivileged_userns_clone=1\`"
    elif sysctl_is /proc/sys/kernel/apparmor_restrict_unprivileged_userns 1; then
        fix="\`sysctl -w kernel.apparmor_restrict_unprivileged_userns=0\`"
    elif sysctl_is /proc/sys/user/max_user_namespaces 0; then
        fix="\`sysctl -w user.max_user_namespaces=15000\`"
    else
        fix="\`sysctl -w kernel.unprivileged_userns_clone=1\` or \`sysctl -w user.max_user_namespaces=15000\`;"
        fix="$fix in a container, allow user namespaces (e.g. docker run --security-opt seccomp=unconfined)"
    fi
    fail "bubblewrap cannot create a user namespace here ($(last_line "$err")); enable them: $fix"
fi
