"""Ipopt options a scenario may set (``solver.options``): an allowlist with types, checked
when the scenario is loaded, before anything runs.

:data:`IPOPT_REGISTRY` is Ipopt's own option registry (Ipopt 3.14 as shipped with CasADi,
read from ``print_options_documentation``; a test compares it with the installed Ipopt):
per option its type (``real``, ``int`` or ``string``), the bounds of a number (value, strict)
and the values a string may take. A scenario may set every registered option except those
in :data:`REFUSED`: the options that name, open or write files or load libraries, and those
that have their own ``solver`` field. A scenario is a document shared between people, so an
option value is data, never a path.
"""

from __future__ import annotations

import math
from typing import Any

INF = math.inf

REFUSED = {
    "output_file": "it writes a file",
    "file_print_level": "it configures output_file",
    "file_append": "it configures output_file",
    "option_file_name": "it reads a file",
    "print_options_documentation": "it prints Ipopt's whole documentation",
    "hsllib": "it loads a library",
    "pardisolib": "it loads a library",
    "linear_solver": "use solver.linear_solver",
    "hessian_approximation": "use solver.hessian",
    "print_level": "use solver.print_level",
    "tol": "use solver.tol",
    "max_iter": "use solver.max_iter",
}
"""Registered options a scenario may not set, with the reason (the message names it)."""

IPOPT_REGISTRY: dict[str, tuple] = {
    "tol": ("real", 0.0, True, INF, True),
    "s_max": ("real", 0.0, True, INF, True),
    "max_iter": ("int", 0.0, False, INF, True),
    "max_wall_time": ("real", 0.0, True, INF, True),
    "max_cpu_time": ("real", 0.0, True, INF, True),
    "dual_inf_tol": ("real", 0.0, True, INF, True),
    "constr_viol_tol": ("real", 0.0, True, INF, True),
    "compl_inf_tol": ("real", 0.0, True, INF, True),
    "acceptable_tol": ("real", 0.0, True, INF, True),
    "acceptable_iter": ("int", 0.0, False, INF, True),
    "acceptable_dual_inf_tol": ("real", 0.0, True, INF, True),
    "acceptable_constr_viol_tol": ("real", 0.0, True, INF, True),
    "acceptable_compl_inf_tol": ("real", 0.0, True, INF, True),
    "acceptable_obj_change_tol": ("real", 0.0, False, INF, True),
    "diverging_iterates_tol": ("real", 0.0, True, INF, True),
    "mu_target": ("real", 0.0, False, INF, True),
    "print_level": ("int", 0.0, False, 12.0, False),
    "output_file": ("string", ("*",)),
    "file_print_level": ("int", 0.0, False, 12.0, False),
    "file_append": ("string", ("yes", "no")),
    "print_user_options": ("string", ("yes", "no")),
    "print_options_documentation": ("string", ("yes", "no")),
    "print_timing_statistics": ("string", ("yes", "no")),
    "print_options_mode": ("string", ("text", "latex", "doxygen")),
    "print_advanced_options": ("string", ("yes", "no")),
    "print_info_string": ("string", ("yes", "no")),
    "inf_pr_output": ("string", ("internal", "original")),
    "print_frequency_iter": ("int", 1.0, False, INF, True),
    "print_frequency_time": ("real", 0.0, False, INF, True),
    "nlp_lower_bound_inf": ("real", -INF, True, INF, True),
    "nlp_upper_bound_inf": ("real", -INF, True, INF, True),
    "fixed_variable_treatment": (
        "string",
        ("make_parameter", "make_parameter_nodual", "make_constraint", "relax_bounds"),
    ),
    "dependency_detector": ("string", ("none", "mumps")),
    "dependency_detection_with_rhs": ("string", ("yes", "no")),
    "num_linear_variables": ("int", 0.0, False, INF, True),
    "jacobian_approximation": ("string", ("exact", "finite-difference-values")),
    "gradient_approximation": ("string", ("exact", "finite-difference-values")),
    "findiff_perturbation": ("real", 0.0, True, INF, True),
    "kappa_d": ("real", 0.0, False, INF, True),
    "bound_relax_factor": ("real", 0.0, False, INF, True),
    "honor_original_bounds": ("string", ("yes", "no")),
    "check_derivatives_for_naninf": ("string", ("yes", "no")),
    "grad_f_constant": ("string", ("yes", "no")),
    "jac_c_constant": ("string", ("yes", "no")),
    "jac_d_constant": ("string", ("yes", "no")),
    "hessian_constant": ("string", ("yes", "no")),
    "nlp_scaling_method": (
        "string",
        ("none", "user-scaling", "gradient-based", "equilibration-based"),
    ),
    "obj_scaling_factor": ("real", -INF, True, INF, True),
    "nlp_scaling_max_gradient": ("real", 0.0, True, INF, True),
    "nlp_scaling_obj_target_gradient": ("real", 0.0, False, INF, True),
    "nlp_scaling_constr_target_gradient": ("real", 0.0, False, INF, True),
    "nlp_scaling_min_value": ("real", 0.0, False, INF, True),
    "bound_push": ("real", 0.0, True, INF, True),
    "bound_frac": ("real", 0.0, True, 0.5, False),
    "slack_bound_push": ("real", 0.0, True, INF, True),
    "slack_bound_frac": ("real", 0.0, True, 0.5, False),
    "constr_mult_init_max": ("real", 0.0, False, INF, True),
    "bound_mult_init_val": ("real", 0.0, True, INF, True),
    "bound_mult_init_method": ("string", ("constant", "mu-based")),
    "least_square_init_primal": ("string", ("no", "yes")),
    "least_square_init_duals": ("string", ("no", "yes")),
    "warm_start_init_point": ("string", ("no", "yes")),
    "warm_start_same_structure": ("string", ("yes", "no")),
    "warm_start_bound_push": ("real", 0.0, True, INF, True),
    "warm_start_bound_frac": ("real", 0.0, True, 0.5, False),
    "warm_start_slack_bound_push": ("real", 0.0, True, INF, True),
    "warm_start_slack_bound_frac": ("real", 0.0, True, 0.5, False),
    "warm_start_mult_bound_push": ("real", 0.0, True, INF, True),
    "warm_start_mult_init_max": ("real", -INF, True, INF, True),
    "warm_start_entire_iterate": ("string", ("no", "yes")),
    "warm_start_target_mu": ("real", -INF, True, INF, True),
    "option_file_name": ("string", ("*",)),
    "replace_bounds": ("string", ("yes", "no")),
    "skip_finalize_solution_call": ("string", ("yes", "no")),
    "timing_statistics": ("string", ("yes", "no")),
    "mu_max_fact": ("real", 0.0, True, INF, True),
    "mu_max": ("real", 0.0, True, INF, True),
    "mu_min": ("real", 0.0, True, INF, True),
    "adaptive_mu_globalization": (
        "string",
        ("kkt-error", "obj-constr-filter", "never-monotone-mode"),
    ),
    "adaptive_mu_kkterror_red_iters": ("int", 0.0, False, INF, True),
    "adaptive_mu_kkterror_red_fact": ("real", 0.0, True, 1.0, True),
    "filter_margin_fact": ("real", 0.0, True, 1.0, True),
    "filter_max_margin": ("real", 0.0, True, INF, True),
    "adaptive_mu_monotone_init_factor": ("real", 0.0, True, INF, True),
    "adaptive_mu_kkt_norm_type": ("string", ("1-norm", "2-norm-squared", "max-norm", "2-norm")),
    "mu_strategy": ("string", ("monotone", "adaptive")),
    "mu_oracle": ("string", ("probing", "loqo", "quality-function")),
    "fixed_mu_oracle": ("string", ("probing", "loqo", "quality-function", "average_compl")),
    "mu_init": ("real", 0.0, True, INF, True),
    "barrier_tol_factor": ("real", 0.0, True, INF, True),
    "mu_linear_decrease_factor": ("real", 0.0, True, 1.0, True),
    "mu_superlinear_decrease_power": ("real", 1.0, True, 2.0, True),
    "tau_min": ("real", 0.0, True, 1.0, True),
    "sigma_max": ("real", 0.0, True, INF, True),
    "sigma_min": ("real", 0.0, False, INF, True),
    "quality_function_norm_type": ("string", ("1-norm", "2-norm-squared", "max-norm", "2-norm")),
    "quality_function_centrality": (
        "string",
        ("none", "log", "reciprocal", "cubed-reciprocal", "none", "cubic"),
    ),
    "quality_function_max_section_steps": ("int", 0.0, False, INF, True),
    "quality_function_section_sigma_tol": ("real", 0.0, False, 1.0, True),
    "quality_function_section_qf_tol": ("real", 0.0, False, 1.0, True),
    "line_search_method": ("string", ("filter", "cg-penalty", "penalty")),
    "alpha_red_factor": ("real", 0.0, True, 1.0, True),
    "accept_every_trial_step": ("string", ("yes", "no")),
    "accept_after_max_steps": ("int", -1.0, False, INF, True),
    "alpha_for_y": (
        "string",
        (
            "primal",
            "bound-mult",
            "min",
            "max",
            "full",
            "min-dual-infeas",
            "safer-min-dual-infeas",
            "primal-and-full",
            "dual-and-full",
            "acceptor",
        ),
    ),
    "alpha_for_y_tol": ("real", 0.0, False, INF, True),
    "tiny_step_tol": ("real", 0.0, False, INF, True),
    "tiny_step_y_tol": ("real", 0.0, False, INF, True),
    "watchdog_shortened_iter_trigger": ("int", 0.0, False, INF, True),
    "watchdog_trial_iter_max": ("int", 1.0, False, INF, True),
    "theta_max_fact": ("real", 0.0, True, INF, True),
    "theta_min_fact": ("real", 0.0, True, INF, True),
    "eta_phi": ("real", 0.0, True, 0.5, True),
    "delta": ("real", 0.0, True, INF, True),
    "s_phi": ("real", 1.0, True, INF, True),
    "s_theta": ("real", 1.0, True, INF, True),
    "gamma_phi": ("real", 0.0, True, 1.0, True),
    "gamma_theta": ("real", 0.0, True, 1.0, True),
    "alpha_min_frac": ("real", 0.0, True, 1.0, True),
    "max_soc": ("int", 0.0, False, INF, True),
    "kappa_soc": ("real", 0.0, True, INF, True),
    "obj_max_inc": ("real", 1.0, True, INF, True),
    "max_filter_resets": ("int", 0.0, False, INF, True),
    "filter_reset_trigger": ("int", 1.0, False, INF, True),
    "corrector_type": ("string", ("none", "affine", "primal-dual")),
    "skip_corr_if_neg_curv": ("string", ("yes", "no")),
    "skip_corr_in_monotone_mode": ("string", ("yes", "no")),
    "corrector_compl_avrg_red_fact": ("real", 0.0, True, INF, True),
    "soc_method": ("int", 0.0, False, 1.0, False),
    "nu_init": ("real", 0.0, True, INF, True),
    "nu_inc": ("real", 0.0, True, INF, True),
    "rho": ("real", 0.0, True, 1.0, True),
    "kappa_sigma": ("real", 0.0, True, INF, True),
    "recalc_y": ("string", ("no", "yes")),
    "recalc_y_feas_tol": ("real", 0.0, True, INF, True),
    "slack_move": ("real", 0.0, False, INF, True),
    "linear_solver": (
        "string",
        ("ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "spral", "mumps", "custom"),
    ),
    "linear_system_scaling": ("string", ("none", "mc19", "slack-based")),
    "hsllib": ("string", ("*",)),
    "pardisolib": ("string", ("*",)),
    "linear_scaling_on_demand": ("string", ("yes", "no")),
    "mehrotra_algorithm": ("string", ("yes", "no")),
    "fast_step_computation": ("string", ("yes", "no")),
    "min_refinement_steps": ("int", 0.0, False, INF, True),
    "max_refinement_steps": ("int", 0.0, False, INF, True),
    "residual_ratio_max": ("real", 0.0, True, INF, True),
    "residual_ratio_singular": ("real", 0.0, True, INF, True),
    "residual_improvement_factor": ("real", 0.0, True, INF, True),
    "neg_curv_test_tol": ("real", 0.0, False, INF, True),
    "neg_curv_test_reg": ("string", ("yes", "no")),
    "max_hessian_perturbation": ("real", 0.0, True, INF, True),
    "min_hessian_perturbation": ("real", 0.0, False, INF, True),
    "perturb_inc_fact_first": ("real", 1.0, True, INF, True),
    "perturb_inc_fact": ("real", 1.0, True, INF, True),
    "perturb_dec_fact": ("real", 0.0, True, 1.0, True),
    "first_hessian_perturbation": ("real", 0.0, True, INF, True),
    "jacobian_regularization_value": ("real", 0.0, False, INF, True),
    "jacobian_regularization_exponent": ("real", 0.0, False, INF, True),
    "perturb_always_cd": ("string", ("yes", "no")),
    "expect_infeasible_problem": ("string", ("yes", "no")),
    "expect_infeasible_problem_ctol": ("real", 0.0, False, INF, True),
    "expect_infeasible_problem_ytol": ("real", 0.0, True, INF, True),
    "start_with_resto": ("string", ("yes", "no")),
    "soft_resto_pderror_reduction_factor": ("real", 0.0, False, INF, True),
    "max_soft_resto_iters": ("int", 0.0, False, INF, True),
    "required_infeasibility_reduction": ("real", 0.0, False, 1.0, True),
    "max_resto_iter": ("int", 0.0, False, INF, True),
    "resto_penalty_parameter": ("real", 0.0, True, INF, True),
    "resto_proximity_weight": ("real", 0.0, False, INF, True),
    "bound_mult_reset_threshold": ("real", 0.0, False, INF, True),
    "constr_mult_reset_threshold": ("real", 0.0, False, INF, True),
    "resto_failure_feasibility_threshold": ("real", 0.0, False, INF, True),
    "limited_memory_aug_solver": ("string", ("sherman-morrison", "extended")),
    "limited_memory_max_history": ("int", 0.0, False, INF, True),
    "limited_memory_update_type": ("string", ("bfgs", "sr1")),
    "limited_memory_initialization": (
        "string",
        ("scalar1", "scalar2", "scalar3", "scalar4", "constant"),
    ),
    "limited_memory_init_val": ("real", 0.0, True, INF, True),
    "limited_memory_init_val_max": ("real", 0.0, True, INF, True),
    "limited_memory_init_val_min": ("real", 0.0, True, INF, True),
    "limited_memory_max_skipping": ("int", 1.0, False, INF, True),
    "hessian_approximation": ("string", ("exact", "limited-memory")),
    "hessian_approximation_space": ("string", ("nonlinear-variables", "all-variables")),
    "derivative_test": ("string", ("none", "first-order", "second-order", "only-second-order")),
    "derivative_test_first_index": ("int", -2.0, False, INF, True),
    "derivative_test_perturbation": ("real", 0.0, True, INF, True),
    "derivative_test_tol": ("real", 0.0, True, INF, True),
    "derivative_test_print_all": ("string", ("yes", "no")),
    "point_perturbation_radius": ("real", 0.0, False, INF, True),
    "ma27_print_level": ("int", 0.0, False, 4.0, False),
    "ma27_pivtol": ("real", 0.0, True, 1.0, True),
    "ma27_pivtolmax": ("real", 0.0, True, 1.0, True),
    "ma27_liw_init_factor": ("real", 1.0, False, INF, True),
    "ma27_la_init_factor": ("real", 1.0, False, INF, True),
    "ma27_meminc_factor": ("real", 1.0, False, INF, True),
    "ma27_skip_inertia_check": ("string", ("yes", "no")),
    "ma27_ignore_singularity": ("string", ("yes", "no")),
    "ma57_print_level": ("int", 0.0, False, INF, True),
    "ma57_pivtol": ("real", 0.0, True, 1.0, True),
    "ma57_pivtolmax": ("real", 0.0, True, 1.0, True),
    "ma57_pre_alloc": ("real", 1.0, False, INF, True),
    "ma57_pivot_order": ("int", 0.0, False, 5.0, False),
    "ma57_automatic_scaling": ("string", ("yes", "no")),
    "ma57_block_size": ("int", 1.0, False, INF, True),
    "ma57_node_amalgamation": ("int", 1.0, False, INF, True),
    "ma57_small_pivot_flag": ("int", 0.0, False, 1.0, False),
    "ma77_print_level": ("int", -INF, True, INF, True),
    "ma77_buffer_lpage": ("int", 1.0, False, INF, True),
    "ma77_buffer_npage": ("int", 1.0, False, INF, True),
    "ma77_file_size": ("int", 1.0, False, INF, True),
    "ma77_maxstore": ("int", 0.0, False, INF, True),
    "ma77_nemin": ("int", 1.0, False, INF, True),
    "ma77_small": ("real", 0.0, False, INF, True),
    "ma77_static": ("real", 0.0, False, INF, True),
    "ma77_u": ("real", 0.0, False, 0.5, False),
    "ma77_umax": ("real", 0.0, False, 0.5, False),
    "ma77_order": ("string", ("amd", "metis")),
    "ma86_print_level": ("int", -INF, True, INF, True),
    "ma86_nemin": ("int", 1.0, False, INF, True),
    "ma86_small": ("real", 0.0, False, INF, True),
    "ma86_static": ("real", 0.0, False, INF, True),
    "ma86_u": ("real", 0.0, False, 0.5, False),
    "ma86_umax": ("real", 0.0, False, 0.5, False),
    "ma86_scaling": ("string", ("none", "mc64", "mc77")),
    "ma86_order": ("string", ("auto", "amd", "metis")),
    "ma97_print_level": ("int", -INF, True, INF, True),
    "ma97_nemin": ("int", 1.0, False, INF, True),
    "ma97_small": ("real", 0.0, False, INF, True),
    "ma97_u": ("real", 0.0, False, 0.5, False),
    "ma97_umax": ("real", 0.0, False, 0.5, False),
    "ma97_scaling": ("string", ("none", "mc30", "mc64", "mc77", "dynamic")),
    "ma97_scaling1": ("string", ("none", "mc30", "mc64", "mc77")),
    "ma97_switch1": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "ma97_scaling2": ("string", ("none", "mc30", "mc64", "mc77")),
    "ma97_switch2": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "ma97_scaling3": ("string", ("none", "mc30", "mc64", "mc77")),
    "ma97_switch3": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "ma97_order": (
        "string",
        ("auto", "best", "amd", "metis", "matched-auto", "matched-metis", "matched-amd"),
    ),
    "ma97_solve_blas3": ("string", ("no", "yes")),
    "pardiso_matching_strategy": (
        "string",
        ("complete", "complete+2x2", "constraints", "no", "yes", "yes", "no"),
    ),
    "pardiso_msglvl": ("int", 0.0, False, INF, True),
    "pardiso_skip_inertia_check": ("string", ("yes", "no")),
    "pardiso_max_iterative_refinement_steps": ("int", -INF, True, INF, True),
    "pardiso_order": ("string", ("amd", "one", "metis", "pmetis", "four", "five")),
    "pardiso_max_iter": ("int", 1.0, False, INF, True),
    "pardiso_iter_relative_tol": ("real", 0.0, True, 1.0, True),
    "pardiso_iter_coarse_size": ("int", 1.0, False, INF, True),
    "pardiso_iter_max_levels": ("int", 1.0, False, INF, True),
    "pardiso_iter_dropping_factor": ("real", 0.0, True, 1.0, True),
    "pardiso_iter_dropping_schur": ("real", 0.0, True, 1.0, True),
    "pardiso_iter_max_row_fill": ("int", 1.0, False, INF, True),
    "pardiso_iter_inverse_norm_factor": ("real", 1.0, True, INF, True),
    "pardiso_iterative": ("string", ("yes", "no")),
    "pardiso_max_droptol_corrections": ("int", 1.0, False, INF, True),
    "spral_cpu_block_size": ("int", 1.0, False, INF, True),
    "spral_gpu_perf_coeff": ("real", 0.0, True, INF, True),
    "spral_ignore_numa": ("string", ("no", "yes")),
    "spral_max_load_inbalance": ("real", 1.0, True, INF, True),
    "spral_min_gpu_work": ("real", 0.0, False, INF, True),
    "spral_nemin": ("int", 1.0, False, INF, True),
    "spral_order": ("string", ("metis", "matching")),
    "spral_pivot_method": ("string", ("aggressive", "block", "threshold")),
    "spral_print_level": ("int", -INF, True, INF, True),
    "spral_scaling": ("string", ("none", "mc64", "auction", "matching", "ruiz", "dynamic")),
    "spral_scaling_1": ("string", ("none", "mc64", "auction", "matching", "ruiz")),
    "spral_scaling_2": ("string", ("none", "mc64", "auction", "matching", "ruiz")),
    "spral_scaling_3": ("string", ("none", "mc64", "auction", "matching", "ruiz")),
    "spral_switch_1": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "spral_switch_2": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "spral_switch_3": (
        "string",
        (
            "never",
            "at_start",
            "at_start_reuse",
            "on_demand",
            "on_demand_reuse",
            "high_delay",
            "high_delay_reuse",
            "od_hd",
            "od_hd_reuse",
        ),
    ),
    "spral_small": ("real", 0.0, True, INF, True),
    "spral_small_subtree_threshold": ("real", 0.0, True, INF, True),
    "spral_u": ("real", 0.0, True, 0.5, False),
    "spral_umax": ("real", 0.0, True, 0.5, False),
    "spral_use_gpu": ("string", ("yes", "no")),
    "mumps_print_level": ("int", 0.0, False, INF, True),
    "mumps_pivtol": ("real", 0.0, False, 1.0, False),
    "mumps_pivtolmax": ("real", 0.0, False, 1.0, False),
    "mumps_mem_percent": ("int", 0.0, False, INF, True),
    "mumps_permuting_scaling": ("int", 0.0, False, 7.0, False),
    "mumps_pivot_order": ("int", 0.0, False, 7.0, False),
    "mumps_scaling": ("int", -2.0, False, 77.0, False),
    "mumps_dep_tol": ("real", -INF, True, INF, True),
}

LINEAR_SOLVERS = IPOPT_REGISTRY["linear_solver"][1]
"""The linear solvers Ipopt knows by name (whether one is available is checked before a
solve, :func:`biooc.solve.linear_solvers.check_linear_solver`)."""


def _bounds_text(lo: float, lo_strict: bool, hi: float, hi_strict: bool) -> str:
    left = "(" if lo_strict else "["
    right = ")" if hi_strict else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


def check_ipopt_option(name: str, value: Any) -> str | None:
    """Why ``name: value`` may not be passed to Ipopt, or None when it may.

    The message names the option, what was found and what is expected (the bounds of a
    number, the values of a string, the closest known option for a typo).
    """
    import difflib

    if name not in IPOPT_REGISTRY:
        close = difflib.get_close_matches(name, list(IPOPT_REGISTRY), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return f"unknown Ipopt option {name!r}{hint}"
    if name in REFUSED:
        return f"Ipopt option {name!r} may not be set in a scenario: {REFUSED[name]}"
    entry = IPOPT_REGISTRY[name]
    kind = entry[0]
    if kind == "string":
        values = entry[1]
        if not isinstance(value, str) or value not in values:
            return f"Ipopt option {name!r} takes one of {', '.join(values)}; found {value!r}"
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"Ipopt option {name!r} takes a number ({kind}); found {value!r}"
    if kind == "int" and not (isinstance(value, int) or float(value).is_integer()):
        return f"Ipopt option {name!r} takes an integer; found {value!r}"
    _, lo, lo_strict, hi, hi_strict = entry
    below = value <= lo if lo_strict else value < lo
    above = value >= hi if hi_strict else value > hi
    if not math.isfinite(value) or below or above:
        bounds = _bounds_text(lo, lo_strict, hi, hi_strict)
        return f"Ipopt option {name!r} must be in {bounds}; found {value!r}"
    return None


def ipopt_value(name: str, value: Any) -> Any:
    """``value`` as Ipopt's type of option ``name`` wants it (an int for an integer option
    given as 5.0)."""
    if IPOPT_REGISTRY[name][0] == "int":
        return int(value)
    if IPOPT_REGISTRY[name][0] == "real":
        return float(value)
    return value
