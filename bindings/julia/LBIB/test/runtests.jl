# Tests of LBIB.jl against a real liblbib (ENV["LBIB_LIBRARY"]); the same scenes as
# tests/bindings/fortran_scene.f90 and test_python.py. Run with
#   LBIB_LIBRARY=/path/to/liblbib.so julia --project=bindings/julia/LBIB -e 'using Pkg; Pkg.test()'
using Test
using LBIB
using LBIB: LBIB_OK, LBIB_EINVAL, LBIB_ESTATE, LBIB_EIO, LBIB_EFORMAT, LBIB_EUNSTABLE, LBIB_ENOMEM,
            LBIB_FIELD_VELOCITY, LBIB_STENCIL_PHI4, LBIB_MODEL_TETHER, LBIB_COLLISION_TRT, LBIB_ENOTSUP,
            LBIB_COLLISION_MRT

function expect_error(f, status, words...)
    err = try
        f()
        nothing
    catch e
        e
    end
    @test err isa LbibError
    err isa LbibError || return
    @test err.status == status
    for w in words
        @test occursin(w, err.message)
    end
end

@testset "LBIB.jl" begin
    @testset "versions" begin
        @test LBIB.lbib_abi_version() == LBIB.LBIB_ABI_VERSION
        @test LBIB.lbib_version_number() == LBIB.LBIB_VERSION_NUMBER
        @test !isempty(LBIB.version())
    end

    @testset "momentum balance of host forces on marker points" begin
        n, nsteps = 16, 200
        f = [2e-4, 1e-4, -5e-5]
        Sim(n, n, n; tau=0.8, stencil=LBIB_STENCIL_PHI4) do sim
            t = 2pi .* (0:11) ./ 12
            x0 = permutedims(hcat(8 .+ 4 .* cos.(t), 8 .+ 4 .* sin.(t), fill(0.3, 12)))  # 3×12
            id = add_mesh!(sim, x0)
            @test mesh_size(sim, id) == (12, 0)
            for _ in 1:nsteps
                set_forces!(sim, id, repeat(f, 1, 12))
                step!(sim)
            end
            @test step_count(sim) == nsteps
            u = view_field(sim, :velocity)
            rho = view_field(sim, :density)
            frc = view_field(sim, :force)
            @test size(u) == (3, n, n, n) && size(rho) == (n, n, n)
            p = [sum(rho[] .* u[][a, :, :, :]) for a in 1:3]
            fsum = vec(sum(frc[], dims=(2, 3, 4)))
            total = 12 .* f
            @test isapprox(fsum, total; rtol=1e-12)
            @test isapprox(p .- fsum ./ 2, nsteps .* total; rtol=1e-9)
            disp = vec(sum(positions(sim, id) .- x0, dims=2)) ./ 12
            @test disp' * f > 0.99 * sqrt(disp' * disp) * sqrt(f' * f)
            @test copy_field(sim, :velocity) == u[]
        end
    end

    @testset "views are zero-copy and expire" begin
        sim = Sim(4, 5, 6; body_force=(1e-5, 0, 0))
        v = view_field(sim, :velocity)
        @test isvalid(v) && size(v) == (3, 4, 5, 6)
        p = Ref{Ptr{Float64}}(C_NULL)
        len = Ref{Int64}(0)
        @test LBIB.lbib_sim_view_field(sim, LBIB_FIELD_VELOCITY, p, len, Ptr{UInt64}(C_NULL)) == LBIB_OK
        @test pointer(v[]) == p[] && len[] == 3 * 4 * 5 * 6
        step!(sim)
        @test !isvalid(v)
        expect_error(() -> v[], LBIB_ESTATE, "expired")
        expect_error(() -> v[1, 1, 1, 1], LBIB_ESTATE)
        w = view_field(sim, :velocity)
        @test minimum(w[][1, :, :, :]) > 0
        close(sim)
        @test !isvalid(w)
        close(sim)  # idempotent
        expect_error(() -> step!(sim), LBIB_EINVAL, "sim is NULL")
    end

    @testset "tethered sphere" begin
        Sim(16, 16, 16; tau=1.0, body_force=(2e-6, 0, 0)) do sim
            id = add_sphere!(sim, (8, 8, 8), 3.0, 2)
            @test mesh_size(sim, id) == (162, 320)
            set_mesh!(sim, id, :model, LBIB_MODEL_TETHER)
            set_mesh!(sim, id, :k_tether, 0.5)
            @test get_mesh(sim, id, :model) == LBIB_MODEL_TETHER
            a = positions(sim, id)
            step!(sim, 2000)
            ftot = vec(sum(forces(sim, id), dims=2))
            @test isapprox(ftot, [-2e-6 * 16^3, 0, 0]; rtol=5e-4, atol=1e-12)
            @test isapprox(eval_forces(sim, id), -0.5 .* (positions(sim, id) .- a); rtol=1e-12)
        end
    end

    @testset "meshes, files and checkpoints" begin
        dir = mktempdir()
        Sim(8, 8, 8) do sim
            @test get_option(sim, :collision) == LBIB_COLLISION_TRT
            @test get_option(sim, :tau) == 1.0
            oct = [1 -1 0 0 0 0; 0 0 1 -1 0 0; 0 0 0 0 1 -1] .* 2.0 .+ 4
            tris = [1 2 1 2 1 2 1 2; 3 5 5 4 6 3 4 6; 5 3 4 5 3 6 6 4]
            id = add_mesh!(sim, oct, tris)
            @test mesh_size(sim, id) == (6, 8)
            @test sort(vec(triangles(sim, id))) == sort(vec(tris))
            s = add_sphere!(sim, (4, 4, 4), 1.5, 1)
            @test mesh_ids(sim) == [id, s]
            remove_mesh!(sim, s)
            @test mesh_ids(sim) == [id]
            step!(sim, 3)
            save_checkpoint(sim, joinpath(dir, "a.ckpt"))
            step!(sim, 4)
            other = load_checkpoint(joinpath(dir, "a.ckpt"))
            @test step_count(other) == 3
            step!(other, 4)
            @test copy_field(other, :velocity) == copy_field(sim, :velocity)
            close(other)
            write_vtk(sim, joinpath(dir, "out"))
            @test isfile(joinpath(dir, "out.vti"))
        end
    end

    @testset "refusals" begin
        expect_error(() -> Sim(0, 4, 4), LBIB_EINVAL, "lbib_sim_create")
        expect_error(() -> Sim(1 << 40, 1 << 40, 4), LBIB_ENOMEM)
        Sim(8, 8, 8) do sim
            id = add_mesh!(sim, [4.0 5.0; 4.0 4.0; 4.0 4.0])
            step!(sim, 3)
            g = generation(sim)
            expect_error(() -> set_option!(sim, :tau, 0.5), LBIB_EINVAL, "tau")
            expect_error(() -> set_option!(sim, :tau, NaN), LBIB_EINVAL, "tau")
            expect_error(() -> set_boundary!(sim, :xmin, :wall), LBIB_ESTATE, "first step")
            expect_error(() -> positions(sim, 999), LBIB_EINVAL, "999")
            expect_error(() -> set_forces!(sim, id, zeros(3, 3)), LBIB_EINVAL, "lbib_mesh_set_forces")
            expect_error(() -> set_forces!(sim, id, [0.0 0.0; 0.0 NaN; 0.0 0.0]), LBIB_EINVAL, "node 1")
            expect_error(() -> load_mesh!(sim, "no/such/file.off"), LBIB_EIO, "no/such/file.off")
            bad = joinpath(mktempdir(), "bad.off")
            write(bad, "OFF\n6 8 0\n1 2\n")
            expect_error(() -> load_mesh!(sim, bad), LBIB_EFORMAT, "bad.off")
            expect_error(() -> load_checkpoint("no/such/file.ckpt"), LBIB_EIO)
            expect_error(() -> set_option!(sim, :no_such_option, 1), LBIB_EINVAL, "LBIB_OPT_NO_SUCH_OPTION")
            expect_error(() -> set_option!(sim, :temperature, -1e-5), LBIB_EINVAL, "TEMPERATURE")
            expect_error(() -> set_mesh!(sim, id, :friction, 0.0), LBIB_EINVAL, "FRICTION")
            expect_error(() -> set_mesh!(sim, id, :node_mass, -1.0), LBIB_EINVAL, "NODE_MASS")
            expect_error(() -> set_velocities!(sim, id, zeros(3, 2)), LBIB_EINVAL, "no mass")
            @test get_mesh(sim, id, :friction) == Inf && get_mesh(sim, id, :node_mass) == 0.0
            @test generation(sim) == g && step_count(sim) == 3
        end
        Sim(6, 6, 6) do sim  # the getters of the body force and of the faces
            set_option!(sim, :body_force, [1e-6, 0.0, -2e-6])
            @test get_option(sim, :body_force) == [1e-6, 0.0, -2e-6]
            set_boundary!(sim, :zmax, :moving_wall, [0.01, 0.0, 0.0])
            @test boundary(sim, :zmax) == (LBIB_BC_MOVING_WALL, [0.01, 0.0, 0.0])
            @test boundary(sim, :zmin)[1] == LBIB_BC_WALL
            expect_error(() -> set_boundary!(sim, :ymin, :wall, [0.01, 0.0, 0.0]), LBIB_EINVAL, "MOVING_WALL")
        end
        Sim(8, 8, 8) do sim  # a launched heavy node: v(1) = m v0/(m + Γ), the fluid at rest
            id = add_mesh!(sim, reshape([3.3, 4.6, 2.8], 3, 1))
            set_mesh!(sim, id, :friction, 0.5)
            set_mesh!(sim, id, :node_mass, 0.5)
            set_velocities!(sim, id, reshape([0.01, -0.004, 0.002], 3, 1))
            @test velocities(sim, id) == reshape([0.01, -0.004, 0.002], 3, 1)
            step!(sim, 1)
            @test isapprox(velocities(sim, id), reshape([0.005, -0.002, 0.001], 3, 1); rtol=1e-15)
        end
        Sim(8, 8, 8) do sim  # a temperature, then MRT: refused, the collision stays TRT
            set_option!(sim, :temperature, 1e-5)
            @test get_option(sim, :temperature) == 1e-5
            expect_error(() -> set_option!(sim, :collision, LBIB_COLLISION_MRT), LBIB_ENOTSUP, "MRT")
            @test get_option(sim, :collision) == LBIB_COLLISION_TRT
        end
        Sim(8, 8, 8) do sim
            id = add_mesh!(sim, reshape([4.0, 4.0, 4.0], 3, 1))
            set_forces!(sim, id, reshape([1e3, 0, 0], 3, 1))
            expect_error(() -> step!(sim, 5), LBIB_EUNSTABLE)
            @test step_count(sim) < 5
        end
    end
end
