# shellcheck shell=sh
# Project environment: `. ./env.sh` (bash, zsh or POSIX sh).
#   - activates .venv (ROS 2 Jazzy from PyPI wheels, colcon, tools)
#   - sources colcon's install/setup.sh (AMENT_PREFIX_PATH, PYTHONPATH of src/* packages)
#   - puts bin/ (acm-sim shim) on PATH
#   - exports FASTDDS_BUILTIN_TRANSPORTS=SHM unless set (ROS_DOMAIN_ID is left to the launcher)
# bash and zsh find this file wherever it is sourced from; plain sh cannot, so under sh
# source it from the repo root or set ACM_ROOT first.

_acm_opts=$-
set +u  # venv activate and colcon's setup.sh read unset variables

_acm_file=
if [ -n "${BASH_VERSION:-}" ]; then
    _acm_file=$BASH_SOURCE
elif [ -n "${ZSH_VERSION:-}" ]; then
    eval '_acm_file=${(%):-%x}'
fi
if [ -n "$_acm_file" ]; then
    ACM_ROOT=$(cd "$(dirname "$_acm_file")" && pwd)
elif [ -n "${ACM_ROOT:-}" ] && [ -f "$ACM_ROOT/env.sh" ]; then
    :
elif [ -f ./env.sh ] && [ -f ./Makefile ]; then
    ACM_ROOT=$(pwd)
else
    echo "env.sh: cannot locate the repo; source it from the repo root or set ACM_ROOT" >&2
    unset _acm_file; case $_acm_opts in *u*) set -u ;; esac; unset _acm_opts
    return 1
fi
export ACM_ROOT
unset _acm_file

_acm_ok=1
if [ ! -f "$ACM_ROOT/.venv/bin/activate" ]; then
    echo "env.sh: $ACM_ROOT/.venv is missing: run 'make setup'" >&2
    _acm_ok=0
else
    . "$ACM_ROOT/.venv/bin/activate"
    # The ros-* wheels install their ament index into the venv prefix: list it so that
    # ament_index_python finds rclpy, sensor_msgs, ... (our packages are prepended below).
    case ":${AMENT_PREFIX_PATH:-}:" in
        *":$VIRTUAL_ENV:"*) ;;
        *) AMENT_PREFIX_PATH=$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH} ;;
    esac
    export AMENT_PREFIX_PATH
    if [ -f "$ACM_ROOT/install/setup.sh" ]; then
        # colcon's setup.sh (POSIX sh; works in bash too) hard-codes this install path
        # and the python that ran colcon; COLCON_CURRENT_PREFIX makes it relocatable.
        COLCON_CURRENT_PREFIX=$ACM_ROOT/install
        . "$ACM_ROOT/install/setup.sh"
        unset COLCON_CURRENT_PREFIX
    else
        echo "env.sh: $ACM_ROOT/install is missing: run 'make setup'" >&2
        _acm_ok=0
    fi
fi

case ":$PATH:" in
    *":$ACM_ROOT/bin:"*) ;;
    *) PATH=$ACM_ROOT/bin:$PATH; export PATH ;;
esac

# Shared memory only: with the default (SUBNET) discovery range this opens no socket at all.
# Not LOCALHOST: rmw_fastrtps then adds a UDP transport (see acm_vehicle_sim/graph/launcher.py).
: "${FASTDDS_BUILTIN_TRANSPORTS:=SHM}"
export FASTDDS_BUILTIN_TRANSPORTS

case $_acm_opts in *u*) set -u ;; esac
unset _acm_opts
if [ "$_acm_ok" = 1 ]; then unset _acm_ok; else unset _acm_ok; return 1; fi
