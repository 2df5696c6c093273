#!/usr/bin/env bash
# A Slurm batch script for an ancfgen model on PETSc over MPI (docs/parallel.md).
# Submit: sbatch docs/parallel.sbatch my_model.py      (tests/docs/test_docs.py checks it parses: bash -n)
#SBATCH --job-name=ancfgen-petsc
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=16        # one MPI rank per core; the kernels and MUMPS run one thread each
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=4G            # see benchmarks/petsc_scaling.py for the memory per rank to expect
#SBATCH --time=01:00:00
#SBATCH --output=ancfgen-%j.out
set -euo pipefail

script=${1:?usage: sbatch docs/parallel.sbatch my_model.py [args...]}
shift

# The environment of the set-up in docs/parallel.md (a venv on a file system every node mounts).
# shellcheck disable=SC1091
source "${ANCFGEN_VENV:-$HOME/venvs/ancfgen}/bin/activate"

# One thread per rank: the ranks already fill the cores.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
# One kernel cache for all ranks and nodes, on the shared file system: the first rank to need a
# kernel compiles it, the others wait on the entry's lock and load it, and later jobs load it.
export ANCFGEN_CACHE_DIR=${ANCFGEN_CACHE_DIR:-$HOME/.cache/ancfgen}

# srun starts the ranks Slurm allocated (OpenMPI built with Slurm's PMIx; else: mpiexec -n "$SLURM_NTASKS").
# Arguments after the script reach PETSc's options database too (-log_view: PETSc's timing table).
srun --mpi=pmix python "$script" "$@" -log_view ":petsc-log-$SLURM_JOB_ID.txt"
