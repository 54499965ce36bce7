//! Run-time compilation of the CAS's straight-line programs to machine code, with Cranelift
//! (the code generator of wasmtime), so that a geometry nobody built in runs at about the speed
//! of the code generated at build time, without a crate build (`TapeDynamics::compiled`,
//! `TreeTape::compiled`).
//!
//! A program becomes one function `f(inputs, outputs)`: each input instruction loads its slot
//! of `inputs` (the tape's layout), each arithmetic instruction is one Cranelift instruction
//! (IEEE `fadd`, `fsub`, `fmul`, `fneg`: no fusing, no reassociation, so the results are the
//! interpreter's bits), and each output is stored where the caller said: into one of up to
//! [`MOST_BUFFERS`] output buffers (`outputs` is an array of their addresses), at any number of
//! places (M's two mirrored entries, say), so that the equations land in the caller's matrices
//! with no copy. sin and cos are not compiled: the caller puts them into
//! `inputs` (the tape does the same), with the kernels of the generated code.
//!
//! This is the one module of the workspace with `unsafe`: turning the compiled code's address
//! into a function pointer, and calling it. The reason and the measurement are in
//! BENCHMARKS.md ("Run-time compiled code"); the call is safe because the function reads only
//! `inputs[..input_len]` and writes only below each output buffer's length it was compiled
//! for, which [`Compiled::run`] checks before every call, and the code lives as long as the module that owns it, which
//! [`Compiled`] keeps.
#![allow(unsafe_code)]

use std::collections::BTreeSet;
use std::mem::ManuallyDrop;

use cranelift_codegen::ir::{immediates::Ieee64, types, AbiParam, InstBuilder, MemFlagsData};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, Module};
use maglev_cas::{Instruction, Output, Program, Symbol};

/// The most output buffers of a compiled program (M, k and g).
pub(crate) const MOST_BUFFERS: usize = 3;

/// The compiled function: reads `inputs`, writes the outputs into the buffers whose addresses
/// `outputs` holds.
type Function = unsafe extern "C" fn(inputs: *const f64, outputs: *const *mut f64);

/// Where a compiled program stores one value: (output buffer, index in it).
pub(crate) type Place = (usize, usize);

/// A program compiled to machine code.
pub(crate) struct Compiled {
    function: Function,
    /// `inputs` must have at least this many numbers: the largest input slot + 1.
    input_len: usize,
    /// Each output buffer must have at least this many numbers: its largest place + 1.
    buffer_len: Vec<usize>,
    /// Owns the code `function` points into; its memory is freed when `Compiled` is dropped
    /// (a `JITModule` dropped without `free_memory` leaks it, by design).
    module: ManuallyDrop<JITModule>,
}

impl Drop for Compiled {
    fn drop(&mut self) {
        // SAFETY: `function` is the only pointer into the module's code, it dies with `self`,
        // and nothing runs it now (`run` borrows `self`); `module` is not used after this.
        unsafe { ManuallyDrop::take(&mut self.module).free_memory() }
    }
}

impl std::fmt::Debug for Compiled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Compiled")
            .field("input_len", &self.input_len)
            .field("buffer_len", &self.buffer_len)
            .finish_non_exhaustive()
    }
}

impl Compiled {
    /// Compiles `program`, whose input `s` is read from `inputs[slot(s)]` (sin and cos too:
    /// the caller computes them), to store output `o` of instruction `n` at the places
    /// `places(o, n)` and zero at `zeros` (entries no output covers). Fails only if Cranelift
    /// cannot compile for this machine or the program is too large to address.
    pub(crate) fn new(
        program: &Program,
        slot: impl Fn(Symbol) -> u32,
        places: impl Fn(Output, u32) -> Vec<Place>,
        zeros: &[Place],
    ) -> Result<Compiled, String> {
        let mut flags = settings::builder();
        flags.set("opt_level", "speed").map_err(|e| e.to_string())?;
        // The IR is built by the code above from a checked program; verifying it again costs
        // a tenth of the compile time.
        flags.set("enable_verifier", "false").map_err(|e| e.to_string())?;
        // A large program spills to a large stack frame: probe it page by page, so that
        // running out of stack is a clean overflow at the guard page, never a write past it.
        flags.set("enable_probestack", "true").map_err(|e| e.to_string())?;
        flags.set("probestack_strategy", "inline").map_err(|e| e.to_string())?;
        let isa = cranelift_native::builder()
            .map_err(|e| format!("Cranelift does not compile for this machine: {e}"))?
            .finish(settings::Flags::new(flags))
            .map_err(|e| e.to_string())?;
        let mut module = JITModule::new(JITBuilder::with_isa(isa, default_libcall_names()));
        let frontend = module.target_config();
        let pointer = frontend.pointer_type();
        let mut context = module.make_context();
        context.func.signature.params.push(AbiParam::new(pointer));
        context.func.signature.params.push(AbiParam::new(pointer));
        let mut input_len = 0usize;
        let mut buffer_len = Vec::new();
        let mut builder_context = FunctionBuilderContext::new();
        {
            let mut b = FunctionBuilder::new(&mut context.func, &mut builder_context);
            let block = b.create_block();
            b.append_block_params_for_function_params(block);
            b.switch_to_block(block);
            b.seal_block(block);
            let (inputs, outputs) = (b.block_params(block)[0], b.block_params(block)[1]);
            // The buffers are the caller's, aligned and never aliased by anything else the
            // function touches.
            let memory = MemFlagsData::trusted();
            let offset = |index: usize| -> Result<i32, String> {
                index
                    .checked_mul(8)
                    .and_then(|bytes| i32::try_from(bytes).ok())
                    .ok_or_else(|| format!("a program with slot {index} is too large to compile"))
            };
            let mut values = Vec::with_capacity(program.instructions.len());
            for instruction in &program.instructions {
                let v = |n: u32| values[n as usize];
                let value = match *instruction {
                    Instruction::Input(s) => {
                        let slot = slot(s) as usize;
                        input_len = input_len.max(slot + 1);
                        b.ins().load(types::F64, memory, inputs, offset(slot)?)
                    }
                    Instruction::Constant(bits) => b.ins().f64const(Ieee64::with_bits(bits)),
                    Instruction::Add(x, y) => b.ins().fadd(v(x), v(y)),
                    Instruction::Sub(x, y) => b.ins().fsub(v(x), v(y)),
                    Instruction::Mul(x, y) => b.ins().fmul(v(x), v(y)),
                    Instruction::Neg(x) => b.ins().fneg(v(x)),
                };
                values.push(value);
            }
            // Each place once (two outputs of one instruction may share one).
            let mut stores: BTreeSet<(Place, Option<u32>)> =
                zeros.iter().map(|&place| (place, None)).collect();
            for &(o, n) in &program.outputs {
                stores.extend(places(o, n).into_iter().map(|place| (place, Some(n))));
            }
            let zero = b.ins().f64const(Ieee64::with_bits(0.0f64.to_bits()));
            let mut bases = Vec::new();
            for ((buffer, index), n) in stores {
                assert!(buffer < MOST_BUFFERS, "at most {MOST_BUFFERS} output buffers");
                while bases.len() <= buffer {
                    let k = bases.len();
                    bases.push(b.ins().load(pointer, memory, outputs, offset(k)?));
                    buffer_len.push(0);
                }
                buffer_len[buffer] = buffer_len[buffer].max(index + 1);
                let value = n.map_or(zero, |n| values[n as usize]);
                b.ins().store(memory, value, bases[buffer], offset(index)?);
            }
            b.ins().return_(&[]);
            b.finalize(frontend);
        }
        let id = module
            .declare_anonymous_function(&context.func.signature)
            .map_err(|e| e.to_string())?;
        module.define_function(id, &mut context).map_err(|e| e.to_string())?;
        module.clear_context(&mut context);
        module.finalize_definitions().map_err(|e| e.to_string())?;
        let code = module.get_finalized_function(id);
        // SAFETY: `code` is the function just defined with the signature (pointer, pointer) and
        // the platform's default calling convention, which is `extern "C"`'s; it stays valid
        // while `module` lives, and `Compiled` owns `module`.
        let function = unsafe { std::mem::transmute::<*const u8, Function>(code) };
        Ok(Compiled { function, input_len, buffer_len, module: ManuallyDrop::new(module) })
    }

    /// Runs the program: its outputs into the buffers at their places (other entries are left
    /// as they are). Panics if `inputs` or a buffer is shorter than the program needs.
    pub(crate) fn run(&self, inputs: &[f64], outputs: [&mut [f64]; MOST_BUFFERS]) {
        let short = outputs.iter().zip(&self.buffer_len).any(|(buffer, &len)| buffer.len() < len);
        assert!(
            inputs.len() >= self.input_len && !short,
            "the compiled program needs {} inputs and output buffers of {:?} (given {} and {:?})",
            self.input_len,
            self.buffer_len,
            inputs.len(),
            outputs.iter().map(|b| b.len()).collect::<Vec<_>>()
        );
        let addresses = outputs.map(|buffer| buffer.as_mut_ptr());
        // SAFETY: the function loads only from inputs[..input_len] and stores only into
        // buffer k below buffer_len[k] (the largest slot and places it was compiled with),
        // checked above; the buffers are distinct exclusive borrows, so nothing overlaps.
        unsafe { (self.function)(inputs.as_ptr(), addresses.as_ptr()) }
    }
}
