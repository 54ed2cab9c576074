"""
    LBIB

Julia bindings of lbib, the lattice Boltzmann + immersed boundary library, over its C
ABI (include/lbib/lbib.h).

Two layers, after HDF5.jl:
- `libLBIB.jl`, generated from the header by tools/bindings/gen_julia_bindings.py: the
  constants (`LBIB_OPT_TAU`, ...) and one function per C function (`lbib_sim_step`, ...),
  each a single `@ccall`.
- this file: `Sim`, a `mutable struct` owning a simulation (idempotent `close`, a
  finalizer that only releases it), fields as Julia arrays `u[3, nx, ny, nz]` /
  `rho[nx, ny, nz]` (copies, or zero-copy `FieldView`s that refuse to be read after the
  simulation changes), meshes named by their Int32 ids, errors as `LbibError`.

The library is opened when the module is loaded (`__init__`), from `ENV["LBIB_LIBRARY"]`
(a full path) if set, else `liblbib` on the system's library path, else the newest
build tree of the source checkout (`<repo>/build*/lib/liblbib.so`).
"""
module LBIB

using Libdl

include("libLBIB.jl")

export Sim, LbibError, FieldView, step!, copy_field, view_field, set_field!, set_option!, get_option,
       set_boundary!, boundary, set_solid!, add_mesh!, add_sphere!, add_rbc!, add_ellipsoid!, load_mesh!, remove_mesh!,
       mesh_ids, mesh_size, positions, velocities, forces, set_forces!, set_positions!, set_anchors!,
       set_velocities!, set_reference!, eval_forces, triangles, set_mesh!, get_mesh, write_vtk, save_checkpoint,
       load_checkpoint, generation, step_count, report

const _lib = Ref{Ptr{Cvoid}}(C_NULL)
const _libpath = Ref{String}("")

"The path of the library that LBIB opened."
libpath() = _libpath[]

function _find_library()
    p = get(ENV, "LBIB_LIBRARY", "")
    if !isempty(p)
        isfile(p) || error("LBIB: LBIB_LIBRARY=$(repr(p)) is not a file")
        return p
    end
    sys = Libdl.find_library(["liblbib", "lbib"])
    isempty(sys) || return sys
    root = normpath(joinpath(@__DIR__, "..", "..", "..", ".."))
    cands = String[]
    for d in readdir(root; join=true)
        startswith(basename(d), "build") && isdir(d) || continue
        f = joinpath(d, "lib", "liblbib.so")
        isfile(f) && push!(cands, f)
    end
    isempty(cands) && error("LBIB: cannot find liblbib; set ENV[\"LBIB_LIBRARY\"] to the full path of liblbib.so")
    return cands[argmax(map(mtime, cands))]
end

function __init__()
    path = _find_library()
    h = Libdl.dlopen(path; throw_error=false)
    h === nothing && error("LBIB: cannot open $(path)")
    _lib[] = h
    _libpath[] = path
    absent = _resolve!(h)
    isempty(absent) || @warn "LBIB: $(path) lacks $(join(absent, ", ")) (older than these bindings?)"
    abi = lbib_abi_version()
    abi == LBIB_ABI_VERSION || error("LBIB: $(path) has ABI version $(abi), these bindings need $(LBIB_ABI_VERSION)")
    return nothing
end

# ---- errors ---------------------------------------------------------------------------

"""
    LbibError(status, message)

A failed lbib call: `status` is the lbib_status code (`LBIB_EINVAL`, ...), `message`
the library's `lbib_last_error()` (or the bindings' own message, e.g. for an expired
view, with status `LBIB_ESTATE`).
"""
struct LbibError <: Exception
    status::Int32
    message::String
end

Base.showerror(io::IO, e::LbibError) =
    print(io, "LbibError(", unsafe_string(lbib_status_string(e.status)), "): ", e.message)

"The message of the last failed lbib call on this thread."
last_error() = unsafe_string(lbib_last_error())

"The library's version string."
version() = unsafe_string(lbib_version_string())

@inline function check(status::Int32)
    status == LBIB_OK || throw(LbibError(status, last_error()))
    return nothing
end

function _vec3(v, what)
    a = collect(Float64, v)
    length(a) == 3 || throw(LbibError(LBIB_EINVAL, "$(what) needs 3 values, got $(length(a))"))
    return a
end

# ---- names of keys -----------------------------------------------------------------

_sym(prefix, s::Symbol) = Symbol(prefix * uppercase(String(s)))
function _key(prefix::String, k)
    k isa Integer && return Int32(k)
    name = _sym(prefix, Symbol(k))
    isdefined(LBIB, name) || throw(LbibError(LBIB_EINVAL, "unknown name $(repr(k)) (no $(name) in lbib.h)"))
    return getfield(LBIB, name)::Int32
end
_field(f) = _key("LBIB_FIELD_", f)
_components(f::Int32) = (f == LBIB_FIELD_VELOCITY || f == LBIB_FIELD_FORCE) ? 3 : 1

# ---- the simulation -------------------------------------------------------------------

"""
    Sim(nx, ny, nz; options...)
    Sim(f, nx, ny, nz; options...)     # do-block form: closes when f returns

A simulation of nx*ny*nz cells (periodic, at rest, TRT, τ = 1). Keyword arguments are
options: `Sim(32, 32, 32; tau=0.8, stencil=LBIB_STENCIL_PHI4, body_force=(1e-6, 0, 0))`.
`close(sim)` destroys it and is idempotent; a closed Sim passes NULL, which the library
refuses (`LbibError` with `LBIB_EINVAL`). The finalizer only releases the simulation.
"""
mutable struct Sim
    ptr::Ptr{lbib_sim}
    nx::Int
    ny::Int
    nz::Int
    function Sim(ptr::Ptr{lbib_sim}, nx::Integer, ny::Integer, nz::Integer)
        s = new(ptr, nx, ny, nz)
        finalizer(_release!, s)
        return s
    end
end

function _release!(s::Sim)
    if s.ptr != C_NULL
        lbib_sim_destroy(s.ptr)
        s.ptr = C_NULL
    end
    return nothing
end

function Sim(nx::Integer, ny::Integer, nz::Integer; options...)
    out = Ref{Ptr{lbib_sim}}(C_NULL)
    check(lbib_sim_create(out, nx, ny, nz))
    s = Sim(out[], nx, ny, nz)
    try
        for (k, v) in options
            set_option!(s, k, v)
        end
    catch
        close(s)
        rethrow()
    end
    return s
end

function Sim(f::Function, args...; kwargs...)
    s = Sim(args...; kwargs...)
    try
        return f(s)
    finally
        close(s)
    end
end

Base.close(s::Sim) = _release!(s)
Base.isopen(s::Sim) = s.ptr != C_NULL
Base.size(s::Sim) = (s.nx, s.ny, s.nz)
Base.unsafe_convert(::Type{Ptr{lbib_sim}}, s::Sim) = s.ptr
Base.show(io::IO, s::Sim) = print(io, "LBIB.Sim($(s.nx)×$(s.ny)×$(s.nz)", isopen(s) ? ", step $(step_count(s)))" : ", closed)")

"Advance `nsteps` time steps."
step!(s::Sim, nsteps::Integer=1) = check(lbib_sim_step(s, nsteps))

function step_count(s::Sim)
    out = Ref{Int64}(0)
    check(lbib_sim_get_step(s, out))
    return out[]
end

function generation(s::Sim)
    out = Ref{UInt64}(0)
    check(lbib_sim_get_generation(s, out))
    return out[]
end

"""
    set_option!(sim, key, value)

`key` is an `LBIB_OPT_*` constant or its name without prefix (`:tau`, `:body_force`);
the option's kind in the header (`OPTION_KIND`) picks lbib_sim_set_real, _set_vec3 or
_set_int (also for keys unknown to these bindings, which the library then refuses).
"""
function set_option!(s::Sim, key, value)
    k = _key("LBIB_OPT_", key)
    kind = get(OPTION_KIND, k, :int)
    if kind === :vec3
        check(lbib_sim_set_vec3(s, k, _vec3(value, "option $(key)")))
    elseif kind === :real
        check(lbib_sim_set_real(s, k, Float64(value)))
    else
        check(lbib_sim_set_int(s, k, Int64(value)))
    end
    return s
end

"Read an option back: an integer, a real, or a 3-vector (`:body_force`)."
function get_option(s::Sim, key)
    k = _key("LBIB_OPT_", key)
    if get(OPTION_KIND, k, :int) === :real
        r = Ref{Float64}(0)
        check(lbib_sim_get_real(s, k, r))
    elseif get(OPTION_KIND, k, :int) === :vec3
        v = zeros(Float64, 3)
        check(lbib_sim_get_vec3(s, k, v))
        return v
    else
        r = Ref{Int64}(0)
        check(lbib_sim_get_int(s, k, r))
    end
    return r[]
end

"A self-report figure (`:max_mach`, `:mass_drift`, ... or an `LBIB_REPORT_*` key)."
function report(s::Sim, key)
    r = Ref{Float64}(0)
    check(lbib_sim_get_real(s, _key("LBIB_REPORT_", key), r))
    return r[]
end

"""
    set_boundary!(sim, face, kind[, velocity])

`face` `:xmin`…`:zmax` (or `LBIB_FACE_*`), `kind` `:periodic`, `:wall`, `:moving_wall`
(or `LBIB_BC_*`); a moving wall takes its 3 velocity components.
"""
function set_boundary!(s::Sim, face, kind, velocity=nothing)
    f = _key("LBIB_FACE_", face)
    b = _key("LBIB_BC_", kind)
    if velocity === nothing
        check(lbib_sim_set_boundary(s, f, b, Ptr{Float64}(C_NULL)))
    else
        check(lbib_sim_set_boundary(s, f, b, _vec3(velocity, "velocity")))
    end
    return s
end

"`(kind, velocity)` of a face: an `LBIB_BC_*` value and the wall velocity (zeros unless moving)."
function boundary(s::Sim, face)
    kind = Ref{Int32}(0)
    v = zeros(Float64, 3)
    check(lbib_sim_get_boundary(s, _key("LBIB_FACE_", face), kind, v))
    return kind[], v
end

"Solid cells from a mask `mask[x, y, z]` (nonzero or true = solid)."
function set_solid!(s::Sim, mask::AbstractArray)
    m = UInt8[x != 0 for x in mask]
    check(lbib_sim_set_solid(s, m, length(m)))
    return s
end

_shape(s::Sim, f::Int32) = _components(f) == 3 ? (3, s.nx, s.ny, s.nz) : (s.nx, s.ny, s.nz)

"""
    copy_field(sim, field) -> Array{Float64}

A copy of `:density`, `:velocity`, `:force` or `:solid`: `u[3, nx, ny, nz]` or
`rho[nx, ny, nz]`, so `u[:, i+1, j+1, k+1]` is the velocity of node (i, j, k).
"""
function copy_field(s::Sim, field)
    f = _field(field)
    a = Array{Float64}(undef, _shape(s, f))
    check(lbib_sim_copy_field(s, f, a, length(a)))
    return a
end

"Set `:density`, `:velocity` or the host `:force` field from an array of its shape."
function set_field!(s::Sim, field, values::AbstractArray)
    f = _field(field)
    v = convert(Array{Float64}, values)
    check(lbib_sim_set_field(s, f, v, length(v)))
    return s
end

"""
    FieldView

A zero-copy, read-only view of a field (from `view_field`). `v[]` (or `parent(v)`,
`v[i...]`) checks the simulation's generation counter and returns the library's
memory wrapped with `unsafe_wrap`; once the simulation has changed (a step, a setter,
a mesh change, `close`) it throws `LbibError(LBIB_ESTATE, ...)`. Do not write through
the array, and do not keep it past the next change: it is not checked, and it is only
kept alive by the view (which holds the Sim).
"""
struct FieldView
    sim::Sim
    field::Int32
    generation::UInt64
    array::Array{Float64}
end

"A zero-copy `FieldView` of a field; see `FieldView`."
function view_field(s::Sim, field)
    f = _field(field)
    p = Ref{Ptr{Float64}}(C_NULL)
    n = Ref{Int64}(0)
    g = Ref{UInt64}(0)
    check(lbib_sim_view_field(s, f, p, n, g))
    shape = _shape(s, f)
    prod(shape) == n[] || throw(LbibError(LBIB_EINTERNAL, "view of $(n[]) values for shape $(shape)"))
    return FieldView(s, f, g[], unsafe_wrap(Array, p[], shape; own=false))
end

"Whether a view still shows the current state (`isvalid(view)`)."
function Base.isvalid(v::FieldView)
    isopen(v.sim) || return false
    out = Ref{UInt64}(0)
    lbib_sim_get_generation(v.sim, out) == LBIB_OK || return false
    return out[] == v.generation
end

function Base.parent(v::FieldView)
    isvalid(v) || throw(LbibError(LBIB_ESTATE, "view of field $(v.field) taken at generation " *
                                               "$(Int(v.generation)) has expired; take a new view"))
    return v.array
end
Base.getindex(v::FieldView) = parent(v)
Base.getindex(v::FieldView, i...) = parent(v)[i...]
Base.size(v::FieldView) = size(v.array)
Base.copy(v::FieldView) = copy(parent(v))

# ---- meshes -------------------------------------------------------------------------
# Meshes are named by their Int32 ids. Positions, forces and velocities are 3×n
# matrices; triangles are 3×m matrices of 1-based vertex numbers (converted from and to
# the C API's 0-based indices).

"""
    add_mesh!(sim, xyz[, tris]) -> id

Nodes `xyz` (3×n), triangles `tris` (3×m, 1-based; none for marker points).
"""
function add_mesh!(s::Sim, xyz::AbstractMatrix, tris::Union{Nothing,AbstractMatrix}=nothing)
    size(xyz, 1) == 3 || throw(LbibError(LBIB_EINVAL, "xyz must be 3×n, got $(size(xyz))"))
    x = convert(Matrix{Float64}, xyz)
    out = Ref{Int32}(0)
    if tris === nothing || isempty(tris)
        check(lbib_mesh_add(s, x, size(x, 2), Ptr{Int32}(C_NULL), 0, out))
    else
        size(tris, 1) == 3 || throw(LbibError(LBIB_EINVAL, "tris must be 3×m, got $(size(tris))"))
        t = Int32[i - 1 for i in tris]
        check(lbib_mesh_add(s, x, size(x, 2), t, size(tris, 2), out))
    end
    return out[]
end

"An icosphere of 10*4^k + 2 nodes; returns its id."
function add_sphere!(s::Sim, centre, radius::Real, subdivisions::Integer=3)
    out = Ref{Int32}(0)
    check(lbib_mesh_add_sphere(s, _vec3(centre, "centre"), radius, subdivisions, out))
    return out[]
end

"A biconcave red blood cell (axis along z); returns its id."
function add_rbc!(s::Sim, centre, radius::Real, subdivisions::Integer=3)
    out = Ref{Int32}(0)
    check(lbib_mesh_add_rbc(s, _vec3(centre, "centre"), radius, subdivisions, out))
    return out[]
end

"An axis-aligned ellipsoid; returns its id."
function add_ellipsoid!(s::Sim, centre, semi_axes, subdivisions::Integer=3)
    out = Ref{Int32}(0)
    check(lbib_mesh_add_ellipsoid(s, _vec3(centre, "centre"), _vec3(semi_axes, "semi_axes"), subdivisions, out))
    return out[]
end

"A mesh read from an OFF, PLY or STL file; returns its id."
function load_mesh!(s::Sim, path::AbstractString)
    out = Ref{Int32}(0)
    check(lbib_mesh_load(s, String(path), out))
    return out[]
end

remove_mesh!(s::Sim, id::Integer) = (check(lbib_mesh_remove(s, id)); s)

function mesh_ids(s::Sim)
    n = Ref{Int64}(0)
    check(lbib_mesh_count(s, n))
    ids = Vector{Int32}(undef, n[])
    check(lbib_mesh_get_ids(s, ids, n[]))
    return ids
end

"(nverts, ntris) of a mesh."
function mesh_size(s::Sim, id::Integer)
    nv = Ref{Int64}(0)
    nt = Ref{Int64}(0)
    check(lbib_mesh_get_size(s, id, nv, nt))
    return (nv[], nt[])
end

function _copy3(fn, s::Sim, id::Integer)
    a = Matrix{Float64}(undef, 3, mesh_size(s, id)[1])
    check(fn(s, id, a, length(a)))
    return a
end

function _set3(fn, s::Sim, id::Integer, values)
    v = convert(Array{Float64}, values)
    check(fn(s, id, v, length(v)))
    return s
end

positions(s::Sim, id::Integer) = _copy3(lbib_mesh_copy_positions, s, id)
velocities(s::Sim, id::Integer) = _copy3(lbib_mesh_copy_velocities, s, id)
"Total node forces of the last step (model + host)."
forces(s::Sim, id::Integer) = _copy3(lbib_mesh_copy_forces, s, id)
"Model forces at the current positions, without stepping."
eval_forces(s::Sim, id::Integer) = _copy3(lbib_mesh_eval_forces, s, id)
"Host forces (3×n); they persist until set again."
set_forces!(s::Sim, id::Integer, f) = _set3(lbib_mesh_set_forces, s, id, f)
set_positions!(s::Sim, id::Integer, x) = _set3(lbib_mesh_set_positions, s, id, x)
"Velocities (3×n) of nodes with mass (node_mass > 0): the start of their update."
set_velocities!(s::Sim, id::Integer, v) = _set3(lbib_mesh_set_velocities, s, id, v)
set_anchors!(s::Sim, id::Integer, x) = _set3(lbib_mesh_set_anchors, s, id, x)
set_reference!(s::Sim, id::Integer, x) = _set3(lbib_mesh_set_reference, s, id, x)

"Triangles as a 3×m matrix of 1-based vertex numbers."
function triangles(s::Sim, id::Integer)
    t = Matrix{Int32}(undef, 3, mesh_size(s, id)[2])
    check(lbib_mesh_copy_triangles(s, id, t, length(t)))
    return t .+ Int32(1)
end

"""
    set_mesh!(sim, id, key, value)

`key` an `LBIB_MESH_*` constant or its name (`:model`, `:ks`, `:k_tether`); `:model`
takes an `LBIB_MODEL_*` constant.
"""
function set_mesh!(s::Sim, id::Integer, key, value)
    k = _key("LBIB_MESH_", key)
    if k == LBIB_MESH_MODEL
        check(lbib_mesh_set_int(s, id, k, Int64(value)))
    else
        check(lbib_mesh_set_real(s, id, k, Float64(value)))
    end
    return s
end

"Read a mesh key: `:model` (an Int64) or a modulus or observable (`:volume`, `:taylor_d`)."
function get_mesh(s::Sim, id::Integer, key)
    k = _key("LBIB_MESH_", key)
    if k == LBIB_MESH_MODEL
        r = Ref{Int64}(0)
        check(lbib_mesh_get_int(s, id, k, r))
    else
        r = Ref{Float64}(0)
        check(lbib_mesh_get_real(s, id, k, r))
    end
    return r[]
end

# ---- files ----------------------------------------------------------------------

"`<prefix>.vti` and `<prefix>_mesh<id>.vtp` for every mesh."
write_vtk(s::Sim, prefix::AbstractString) = check(lbib_write_vtk(s, String(prefix)))

"A checkpoint that `load_checkpoint` continues bit-identically."
save_checkpoint(s::Sim, path::AbstractString) = check(lbib_checkpoint_save(s, String(path)))

"A new Sim from a checkpoint file."
function load_checkpoint(path::AbstractString)
    out = Ref{Ptr{lbib_sim}}(C_NULL)
    check(lbib_checkpoint_load(out, String(path)))
    nx, ny, nz = Ref{Int64}(0), Ref{Int64}(0), Ref{Int64}(0)
    st = lbib_sim_get_size(out[], nx, ny, nz)
    if st != LBIB_OK
        lbib_sim_destroy(out[])
        check(st)
    end
    return Sim(out[], nx[], ny[], nz[])
end

end # module
