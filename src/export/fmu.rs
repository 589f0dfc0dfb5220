//! `bgl export --to fmu`: an FMI 2.0 FMU for Model Exchange and Co-Simulation.
//!
//! The binary is the C export ([`super::c`]) with the fmi2 functions around it, compiled
//! by the system's C compiler into `binaries/linux64/MODEL.so`: the FMU then needs
//! nothing of bgl, runs at the speed of compiled code, and its source travels with it
//! (`sources/MODEL.c`). Value references: the states, their derivatives, the parameters,
//! the outputs, in that order; the event indicators are the model's relations (`a - b` of
//! each `a < b`), whose truth the FMU holds between events as bgl's solver does. For
//! co-simulation CVODE runs inside: the static SUNDIALS libraries bgl is built with are
//! linked into the binary.
//!
//! Packaging compiles and so runs a program: the one place in the library that does.

use super::c::{model_file, program};
use super::{identifier, Facts};
use crate::compile::c_number;
use crate::diagnostics::{code, Diagnostic, Result};
use std::fmt::Write;
use std::io::Write as _;
use std::path::Path;

/// The FMU's files: `modelDescription.xml` and the C source of its binary.
pub struct Fmu {
    pub identifier: String,
    pub model_description: String,
    pub source: String,
}

/// Which FMI interfaces an FMU offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    ModelExchange,
    CoSimulation,
    Both,
}

impl Kind {
    fn model_exchange(self) -> bool {
        self != Kind::CoSimulation
    }

    fn co_simulation(self) -> bool {
        self != Kind::ModelExchange
    }
}

pub fn fmu(facts: &Facts, kind: Kind) -> Result<Fmu> {
    let identifier = identifier(&facts.name);
    let program = program(facts)?;
    let mut source = model_file(facts, &program);
    let guid = guid(&source);
    let nominals = facts.nominals();
    let _ = writeln!(
        source,
        "\n#define BGL_GUID \"{guid}\"\n\
         #define BGL_MODEL_EXCHANGE {}\n\
         #define BGL_CO_SIMULATION {}\n\
         /* Whether each state's start follows from the parameters (initial=\"calculated\"). */\n\
         static const int bgl_start_calculated[] = {{{}}};\n\
         /* Each state's scale, from bgl's run at these parameter values. */\n\
         static const double bgl_nominals[] = {{{}}};\n",
        kind.model_exchange() as u8,
        kind.co_simulation() as u8,
        facts
            .starts
            .iter()
            .map(|e| (facts.uses_parameters(e) as u8).to_string())
            .chain(["0".to_string()])
            .collect::<Vec<_>>()
            .join(", "),
        nominals
            .iter()
            .map(|v| c_number(*v))
            .chain(["0".to_string()])
            .collect::<Vec<_>>()
            .join(", "),
    );
    source.push_str(FMI2);
    source.push_str(FMI2_CS);
    let model_description = model_description(
        facts,
        &identifier,
        &guid,
        program.event_count(),
        &nominals,
        kind,
    );
    Ok(Fmu {
        identifier,
        model_description,
        source,
    })
}

/// A GUID from the source's hash: the same model gives the same one.
fn guid(source: &str) -> String {
    use std::hash::{Hash, Hasher};
    let mut parts = [0u64; 2];
    for (k, p) in parts.iter_mut().enumerate() {
        let mut h = rustc_hash::FxHasher::default();
        (k, source).hash(&mut h);
        *p = h.finish();
    }
    let hex = format!("{:016x}{:016x}", parts[0], parts[1]);
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

fn xml_escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c if (c as u32) < 0x20 => s.push(' '),
            c => s.push(c),
        }
    }
    s
}

/// The XML number form of a start value.
fn xml_number(v: f64) -> String {
    format!("{v:?}")
}

fn model_description(
    facts: &Facts,
    identifier: &str,
    guid: &str,
    events: usize,
    nominals: &[f64],
    kind: Kind,
) -> String {
    let mut out = String::new();
    let x = &facts.experiment;
    let description = facts
        .analysis
        .model
        .doc
        .as_deref()
        .map(|d| format!(" description=\"{}\"", xml_escape(d)))
        .unwrap_or_default();
    let common = "canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" \
                  canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"";
    let mut interfaces = String::new();
    if kind.model_exchange() {
        let _ = writeln!(
            interfaces,
            "  <ModelExchange modelIdentifier=\"{identifier}\" {common}/>"
        );
    }
    if kind.co_simulation() {
        let _ = writeln!(
            interfaces,
            "  <CoSimulation modelIdentifier=\"{identifier}\" \
             canHandleVariableCommunicationStepSize=\"true\" {common}/>"
        );
    }
    let _ = writeln!(
        out,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{guid}\"{description} \
         generationTool=\"bgl {}\" variableNamingConvention=\"flat\" \
         numberOfEventIndicators=\"{events}\">\n{interfaces}  \
         <DefaultExperiment startTime=\"{}\" stopTime=\"{}\" tolerance=\"{}\" stepSize=\"{}\"/>\n  \
         <ModelVariables>",
        xml_escape(&facts.name),
        env!("CARGO_PKG_VERSION"),
        xml_number(x.start),
        xml_number(x.stop),
        xml_number(x.rtol),
        xml_number(x.interval),
    );
    let mut index = 0;
    let mut variable = |out: &mut String,
                        name: &str,
                        attributes: &str,
                        real: &str,
                        doc: &Option<String>| {
        index += 1;
        let doc = doc
            .as_deref()
            .map(|d| format!(" description=\"{}\"", xml_escape(d)))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\"{doc} {attributes}><Real{real}/></ScalarVariable>",
            xml_escape(name),
            index - 1
        );
        index
    };
    let mut initial_unknowns = Vec::new();
    for (i, s) in facts.states.iter().enumerate() {
        let calculated = facts.uses_parameters(&facts.starts[i]);
        let nominal = format!(" nominal=\"{}\"", xml_number(nominals[i]));
        let (initial, real) = if calculated {
            ("calculated".to_string(), nominal)
        } else {
            let start = xml_number(facts.start_values[i]);
            ("exact".to_string(), format!(" start=\"{start}\"{nominal}"))
        };
        let k = variable(
            &mut out,
            &s.name,
            &format!("causality=\"local\" variability=\"continuous\" initial=\"{initial}\""),
            &real,
            &s.doc,
        );
        if calculated {
            initial_unknowns.push(k);
        }
    }
    let mut derivatives = Vec::new();
    for (i, s) in facts.states.iter().enumerate() {
        let k = variable(
            &mut out,
            &format!("der({})", s.name),
            "causality=\"local\" variability=\"continuous\"",
            &format!(" derivative=\"{}\"", i + 1),
            &None,
        );
        derivatives.push(k);
        initial_unknowns.push(k);
    }
    // A parameter in a start value (or one that a bound parameter in a start value
    // follows) takes effect only at initialisation: fixed; the others may change between
    // steps (tunable).
    let mut fixed: Vec<bool> = facts
        .parameters
        .iter()
        .map(|p| facts.starts.iter().any(|e| e.depends_on(p.sym)))
        .collect();
    for (i, p) in facts.parameters.iter().enumerate() {
        if fixed[i] && !p.free {
            for (j, q) in facts.parameters.iter().enumerate() {
                fixed[j] |= p.binding.depends_on(q.sym);
            }
        }
    }
    for (i, p) in facts.parameters.iter().enumerate() {
        if !p.free {
            fixed[i] |= facts
                .parameters
                .iter()
                .zip(fixed.clone())
                .any(|(q, f)| f && p.binding.depends_on(q.sym));
        }
    }
    for (p, fixed) in facts.parameters.iter().zip(fixed) {
        let variability = if fixed { "fixed" } else { "tunable" };
        if p.free {
            variable(
                &mut out,
                &p.name,
                &format!("causality=\"parameter\" variability=\"{variability}\" initial=\"exact\""),
                &format!(" start=\"{}\"", xml_number(p.value)),
                &p.doc,
            );
        } else {
            let k = variable(
                &mut out,
                &p.name,
                &format!("causality=\"calculatedParameter\" variability=\"{variability}\" initial=\"calculated\""),
                "",
                &p.doc,
            );
            initial_unknowns.push(k);
        }
    }
    let mut outputs = Vec::new();
    for o in &facts.outputs {
        let k = variable(
            &mut out,
            &o.name,
            "causality=\"output\" variability=\"continuous\"",
            "",
            &o.doc,
        );
        outputs.push(k);
        initial_unknowns.push(k);
    }
    initial_unknowns.sort_unstable();
    let unknowns = |list: &[usize]| -> String {
        list.iter()
            .map(|k| format!("      <Unknown index=\"{k}\"/>\n"))
            .collect()
    };
    let section = |name: &str, list: &[usize]| {
        if list.is_empty() {
            String::new()
        } else {
            format!("    <{name}>\n{}    </{name}>\n", unknowns(list))
        }
    };
    let _ = write!(
        out,
        "  </ModelVariables>\n  <ModelStructure>\n{}{}{}  </ModelStructure>\n</fmiModelDescription>\n",
        section("Outputs", &outputs),
        section("Derivatives", &derivatives),
        section("InitialUnknowns", &initial_unknowns),
    );
    out
}

/// Compiles the FMU's binary with the C compiler `cc` and zips it with its description
/// and source.
pub fn package(fmu: &Fmu, cc: &std::ffi::OsStr) -> Result<Vec<u8>> {
    let dir =
        std::env::temp_dir().join(format!("bgl-fmu-{}-{}", std::process::id(), fmu.identifier));
    let result = build(fmu, &dir, cc);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn build(fmu: &Fmu, dir: &Path, compiler: &std::ffi::OsStr) -> Result<Vec<u8>> {
    let io = |what: &str, e: std::io::Error| {
        vec![Diagnostic::error(code::IO, format!("{what}: {e}"))
            .help("check the free space of the temporary folder")]
    };
    std::fs::create_dir_all(dir).map_err(|e| io("cannot make a temporary folder", e))?;
    let source = dir.join(format!("{}.c", fmu.identifier));
    let library = dir.join(format!("{}.so", fmu.identifier));
    std::fs::write(&source, &fmu.source).map_err(|e| io("cannot write the C source", e))?;
    let mut libraries = Vec::new();
    for (name, bytes) in SUNDIALS {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| io("cannot write SUNDIALS's libraries", e))?;
        libraries.push(path);
    }
    let run = std::process::Command::new(compiler)
        .args(["-shared", "-fPIC", "-O2", "-o"])
        .arg(&library)
        .arg(&source)
        .args(&libraries)
        .arg("-lm")
        .output();
    match run {
        Err(e) => {
            return Err(vec![Diagnostic::error(
            code::NO_COMPILER,
            format!(
                "cannot run the C compiler `{}`: {e}",
                compiler.to_string_lossy()
            ),
        )
        .help(
            "an FMU's binary is compiled C: install one (`apt-get install gcc`), or name it in CC",
        )])
        }
        Ok(o) if !o.status.success() => {
            let said = String::from_utf8_lossy(&o.stderr);
            let first: Vec<&str> = said.lines().take(5).collect();
            return Err(vec![Diagnostic::error(
                code::NO_COMPILER,
                format!(
                    "the C compiler failed on the FMU's source: {}",
                    first.join(" / ")
                ),
            )
            .help(
                "this is a bug in bgl's export: please report it with the model",
            )]);
        }
        Ok(_) => {}
    }
    let binary = std::fs::read(&library).map_err(|e| io("cannot read the compiled binary", e))?;
    zip_files(&[
        (
            "modelDescription.xml".to_string(),
            fmu.model_description.as_bytes(),
        ),
        (format!("binaries/linux64/{}.so", fmu.identifier), &binary),
        (
            format!("sources/{}.c", fmu.identifier),
            fmu.source.as_bytes(),
        ),
    ])
    .map_err(|e| io("cannot pack the FMU", e))
}

/// The static SUNDIALS libraries bgl itself is linked with (see build.rs), in link
/// order: co-simulation runs CVODE inside the FMU.
const SUNDIALS: [(&str, &[u8]); 6] = [
    (
        "libsundials_cvode.a",
        include_bytes!(concat!(env!("BGL_SUNDIALS_LIB"), "/libsundials_cvode.a")),
    ),
    (
        "libsundials_sunlinsoldense.a",
        include_bytes!(concat!(
            env!("BGL_SUNDIALS_LIB"),
            "/libsundials_sunlinsoldense.a"
        )),
    ),
    (
        "libsundials_sunmatrixdense.a",
        include_bytes!(concat!(
            env!("BGL_SUNDIALS_LIB"),
            "/libsundials_sunmatrixdense.a"
        )),
    ),
    (
        "libsundials_sunnonlinsolnewton.a",
        include_bytes!(concat!(
            env!("BGL_SUNDIALS_LIB"),
            "/libsundials_sunnonlinsolnewton.a"
        )),
    ),
    (
        "libsundials_nvecserial.a",
        include_bytes!(concat!(
            env!("BGL_SUNDIALS_LIB"),
            "/libsundials_nvecserial.a"
        )),
    ),
    (
        "libsundials_core.a",
        include_bytes!(concat!(env!("BGL_SUNDIALS_LIB"), "/libsundials_core.a")),
    ),
];

fn zip_files(files: &[(String, &[u8])]) -> std::io::Result<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .unix_permissions(0o644);
    for (name, contents) in files {
        zip.start_file(name.as_str(), options)?;
        zip.write_all(contents)?;
    }
    Ok(zip.finish()?.into_inner())
}

/// The fmi2 functions for Model Exchange, over the slots of `MODEL.c`.
const FMI2: &str = r#"
/* ---- FMI 2.0 for Model Exchange ---- */
#include <stdlib.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

#define EXPORT __attribute__((visibility("default")))

/* The parts of SUNDIALS (7.1, linked in) that co-simulation uses. */
typedef struct _generic_N_Vector *N_Vector;
typedef struct _generic_SUNMatrix *SUNMatrix;
typedef struct _generic_SUNLinearSolver *SUNLinearSolver;
typedef struct SUNContext_ *SUNContext;
typedef long long sunindextype;
int SUNContext_Create(int comm, SUNContext *context);
int SUNContext_Free(SUNContext *context);
N_Vector N_VNew_Serial(sunindextype n, SUNContext context);
void N_VDestroy(N_Vector v);
double *N_VGetArrayPointer(N_Vector v);
SUNMatrix SUNDenseMatrix(sunindextype rows, sunindextype columns, SUNContext context);
double *SUNDenseMatrix_Data(SUNMatrix A);
void SUNMatDestroy(SUNMatrix A);
SUNLinearSolver SUNLinSol_Dense(N_Vector y, SUNMatrix A, SUNContext context);
int SUNLinSolFree(SUNLinearSolver S);
void *CVodeCreate(int method, SUNContext context);
int CVodeInit(void *cvode, int (*f)(double, N_Vector, N_Vector, void *), double t0, N_Vector y0);
int CVodeReInit(void *cvode, double t0, N_Vector y0);
int CVodeSVtolerances(void *cvode, double rtol, N_Vector atol);
int CVodeSetUserData(void *cvode, void *data);
int CVodeSetLinearSolver(void *cvode, SUNLinearSolver solver, SUNMatrix A);
int CVodeSetJacFn(void *cvode, int (*jacobian)(double, N_Vector, N_Vector, SUNMatrix, void *,
                                               N_Vector, N_Vector, N_Vector));
int CVodeSetMaxNumSteps(void *cvode, long steps);
int CVodeSetMaxStep(void *cvode, double hmax);
int CVodeSetStopTime(void *cvode, double t);
int CVode(void *cvode, double tout, N_Vector y, double *tret, int task);
int CVodeGetDky(void *cvode, double t, int k, N_Vector dky);
void CVodeFree(void **cvode);
#define CV_BDF 2
#define CV_ONE_STEP 2

typedef struct {
    double in[BGL_SLOTS + 1];
    /* The event indicators at the last completed step: which side a relation came from
       when it ends exactly on its edge. */
    double before[BGL_RELATIONS + 1];
    int have_before;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char name[128];
    /* Co-simulation: CVODE and its vectors, the tolerance asked for, and whether a stop
       condition ended the run (at last_time). */
    int cs;
    void *cvode;
    SUNContext context;
    N_Vector y, atol;
    SUNMatrix jacobian;
    SUNLinearSolver solver;
    double tolerance;
    int terminated;
    double last_time;
    /* The run's length, and which gaps' peaks are watched over it (bgl_watch). */
    double span;
    int watched[BGL_SLOPES + 1];
} Instance;

#define V_STATES 0
#define V_DERIVATIVES BGL_STATES
#define V_PARAMETERS (2 * BGL_STATES)
#define V_OUTPUTS (2 * BGL_STATES + BGL_PARAMETERS)
#define V_END (V_OUTPUTS + BGL_OUTPUTS)

static fmi2Status fail(Instance *m, const char *message)
{
    if (m && m->logger)
        m->logger(m->environment, m->name, fmi2Error, "error", "%s", message);
    return fmi2Error;
}

/* The states' start values that follow from the parameters. */
static void starts(Instance *m)
{
    double x[BGL_STATES + 1];
    int i;
    bgl_update_parameters(m->in);
    bgl_starts(m->in, x);
    for (i = 0; i < BGL_STATES; i++) m->in[i] = x[i];
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *m;
    (void)resources; (void)visible; (void)logging;
    int kind_ok = type == fmi2ModelExchange ? BGL_MODEL_EXCHANGE : BGL_CO_SIMULATION;
    if (!kind_ok || !guid || strcmp(guid, BGL_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "%s", !kind_ok ? "this FMU was exported without that interface"
                                             : "the GUID does not match modelDescription.xml");
        return NULL;
    }
    m = (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->logger = functions ? functions->logger : 0;
    m->environment = functions ? functions->componentEnvironment : 0;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    m->cs = type == fmi2CoSimulation;
    m->tolerance = bgl_tolerance;
    m->span = bgl_stop_time - bgl_start_time;
    bgl_defaults(m->in);
    starts(m);
    m->in[BGL_TIME] = bgl_start_time;
    return m;
}

static void free_solver(Instance *m)
{
    if (m->cvode) CVodeFree(&m->cvode);
    if (m->solver) SUNLinSolFree(m->solver);
    if (m->jacobian) SUNMatDestroy(m->jacobian);
    if (m->y) N_VDestroy(m->y);
    if (m->atol) N_VDestroy(m->atol);
    if (m->context) SUNContext_Free(&m->context);
    m->cvode = 0; m->solver = 0; m->jacobian = 0; m->y = 0; m->atol = 0; m->context = 0;
}

static fmi2Status start_solver(Instance *m);

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c) free_solver((Instance *)c);
    free(c);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                                      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    if (stop_defined && stop > start) ((Instance *)c)->span = stop - start;
    ((Instance *)c)->in[BGL_TIME] = start;
    if (tolerance_defined && tolerance > 0) ((Instance *)c)->tolerance = tolerance;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    double x[BGL_STATES + 1], dx[BGL_STATES + 1];
    int i;
    for (i = 0; i < BGL_STATES; i++) x[i] = m->in[i];
    starts(m);
    /* Starts set by the importer (states of initial="exact") are kept. */
    for (i = 0; i < BGL_STATES; i++)
        if (!bgl_start_calculated[i]) m->in[i] = x[i];
    bgl_init_modes(m->in, 1e-9 * fmax(1.0, fabs(bgl_stop_time - bgl_start_time)));
    bgl_rhs(m->in, dx);
    for (i = 0; i < BGL_STATES; i++)
        if (!isfinite(dx[i])) return fail(m, "a derivative is not finite at the start");
    m->have_before = 0;
    m->terminated = 0;
    m->last_time = m->in[BGL_TIME];
    return m->cs ? start_solver(m) : fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *m = (Instance *)c;
    free_solver(m);
    bgl_defaults(m->in);
    starts(m);
    m->in[BGL_TIME] = bgl_start_time;
    m->have_before = 0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *m = (Instance *)c;
    double dx[BGL_STATES + 1], y[BGL_OUTPUTS + 1];
    size_t i;
    int have_dx = 0, have_y = 0;
    for (i = 0; i < nvr; i++) {
        unsigned r = vr[i];
        if (r < V_DERIVATIVES) value[i] = m->in[r];
        else if (r < V_PARAMETERS) {
            if (!have_dx) bgl_rhs(m->in, dx), have_dx = 1;
            value[i] = dx[r - V_DERIVATIVES];
        } else if (r < V_OUTPUTS) value[i] = m->in[BGL_FIRST_PARAMETER + (r - V_PARAMETERS)];
        else if (r < V_END) {
            if (!have_y) bgl_outputs(m->in, y), have_y = 1;
            value[i] = y[r - V_OUTPUTS];
        } else return fail(m, "no variable has this value reference");
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        unsigned r = vr[i];
        if (r < V_DERIVATIVES && !bgl_start_calculated[r]) m->in[r] = value[i];
        else if (r >= V_PARAMETERS && r < V_OUTPUTS && bgl_parameter_free[r - V_PARAMETERS])
            m->in[BGL_FIRST_PARAMETER + (r - V_PARAMETERS)] = value[i];
        else return fail(m, "this variable cannot be set");
    }
    bgl_update_parameters(m->in);
    return fmi2OK;
}

#define NO_VALUES(kind, type)                                                              \
    EXPORT fmi2Status fmi2Get##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[]) \
    { (void)vr; (void)v; return n == 0 ? fmi2OK : fail((Instance *)c, "no such variable"); } \
    EXPORT fmi2Status fmi2Set##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, const type v[]) \
    { (void)vr; (void)v; return n == 0 ? fmi2OK : fail((Instance *)c, "no such variable"); }
NO_VALUES(Integer, fmi2Integer)
NO_VALUES(Boolean, fmi2Boolean)
NO_VALUES(String, fmi2String)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)s; (void)b; (void)n; return fail((Instance *)c, "no FMU state"); }
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz,
                                               const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fail((Instance *)c, "no directional derivatives");
}

EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *m = (Instance *)c;
    double t = m->in[BGL_TIME], near = 1e-12 * fmax(1.0, fabs(t)), next = INFINITY;
    double crossing[2 * BGL_TIME_RELATIONS + 1];
    int forced[BGL_RELATIONS + 1], i;
    /* A relation in time alone switches at its time event, whatever the rounding of its
       gap there; the others follow the state. */
    for (i = 0; i < BGL_RELATIONS; i++) forced[i] = 0;
    bgl_crossings(m->in, crossing);
    for (i = 0; i < BGL_TIME_RELATIONS; i++) {
        int k = bgl_time_relation[i];
        double at = crossing[2 * i], rate = crossing[2 * i + 1];
        if (fabs(t - at) <= near) {
            m->in[BGL_FIRST_MODE + k] = rate > 0 ? bgl_after_rising[k] : bgl_after_falling[k];
            forced[k] = 1;
        } else if (at > t && at < next) {
            next = at;
        }
    }
    bgl_update_modes(m->in, m->have_before ? m->before : 0, forced);
    next = bgl_next_corner(m->in, t, next);
    info->newDiscreteStatesNeeded = 0;
    info->terminateSimulation = bgl_stopped(m->in);
    info->nominalsOfContinuousStatesChanged = 0;
    info->valuesOfContinuousStatesChanged = 0;
    info->nextEventTimeDefined = isfinite(next);
    info->nextEventTime = isfinite(next) ? next : 0.0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior,
                                              fmi2Boolean *enter_event_mode, fmi2Boolean *terminate)
{
    Instance *m = (Instance *)c;
    (void)no_set_prior;
    bgl_gaps(m->in, m->before);
    m->have_before = 1;
    *enter_event_mode = bgl_crossed(m->in);
    *terminate = 0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Instance *)c)->in[BGL_TIME] = t; return fmi2OK; }

EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    Instance *m = (Instance *)c;
    size_t i;
    if (n != BGL_STATES) return fail(m, "wrong number of states");
    for (i = 0; i < n; i++) m->in[i] = x[i];
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n)
{
    Instance *m = (Instance *)c;
    double d[BGL_STATES + 1];
    size_t i;
    if (n != BGL_STATES) return fail(m, "wrong number of states");
    bgl_rhs(m->in, d);
    for (i = 0; i < n; i++) {
        if (!isfinite(d[i])) return fail(m, "a derivative is not finite");
        dx[i] = d[i];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n)
{
    Instance *m = (Instance *)c;
    double g[BGL_RELATIONS + 1];
    size_t i;
    if (n != BGL_RELATIONS) return fail(m, "wrong number of event indicators");
    bgl_gaps(m->in, g);
    for (i = 0; i < n; i++) z[i] = g[i];
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    Instance *m = (Instance *)c;
    size_t i;
    if (n != BGL_STATES) return fail(m, "wrong number of states");
    for (i = 0; i < n; i++) x[i] = m->in[i];
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    size_t i;
    (void)c;
    for (i = 0; i < n && i < BGL_STATES; i++) x[i] = bgl_nominals[i];
    return fmi2OK;
}
"#;

/// Co-simulation: `fmi2DoStep` integrates with CVODE (BDF, the analytic Jacobian, dense
/// linear algebra) one step at a time, and after each step looks for a relation whose
/// truth the state now contradicts: it places the crossing by bisection on CVODE's
/// interpolant within the step, switches the mode there and restarts, as bgl's own
/// solver does with its root finding.
const FMI2_CS: &str = r#"
/* ---- FMI 2.0 for Co-Simulation, with CVODE ---- */

static int cs_rhs(double t, N_Vector y, N_Vector dy, void *data)
{
    Instance *m = (Instance *)data;
    double *x = N_VGetArrayPointer(y), *d = N_VGetArrayPointer(dy);
    int i;
    for (i = 0; i < BGL_STATES; i++) m->in[i] = x[i];
    m->in[BGL_TIME] = t;
    bgl_rhs(m->in, d);
    for (i = 0; i < BGL_STATES; i++)
        if (!isfinite(d[i])) return 1; /* recoverable: CVODE tries a smaller step */
    return 0;
}

static int cs_jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, void *data,
                       N_Vector t1, N_Vector t2, N_Vector t3)
{
    Instance *m = (Instance *)data;
    double *x = N_VGetArrayPointer(y), *a = SUNDenseMatrix_Data(J);
    double values[BGL_JACOBIAN_ENTRIES + 1];
    int i;
    (void)fy; (void)t1; (void)t2; (void)t3;
    for (i = 0; i < BGL_STATES; i++) m->in[i] = x[i];
    m->in[BGL_TIME] = t;
    bgl_jacobian(m->in, values);
    for (i = 0; i < BGL_STATES * BGL_STATES; i++) a[i] = 0.0;
    /* Column-major. */
    for (i = 0; i < BGL_JACOBIAN_ENTRIES; i++)
        a[bgl_jacobian_columns[i] * BGL_STATES + bgl_jacobian_rows[i]] = values[i];
    return 0;
}

static fmi2Status start_solver(Instance *m)
{
    double *x, *atol, largest;
    int i;
    free_solver(m);
    bgl_watch(m->in, m->span, m->watched);
    if (BGL_STATES == 0) return fmi2OK;
    if (SUNContext_Create(0, &m->context) != 0) return fail(m, "cannot start SUNDIALS");
    m->y = N_VNew_Serial(BGL_STATES, m->context);
    m->atol = N_VNew_Serial(BGL_STATES, m->context);
    m->cvode = CVodeCreate(CV_BDF, m->context);
    m->jacobian = SUNDenseMatrix(BGL_STATES, BGL_STATES, m->context);
    if (!m->y || !m->atol || !m->cvode || !m->jacobian) return fail(m, "out of memory");
    m->solver = SUNLinSol_Dense(m->y, m->jacobian, m->context);
    x = N_VGetArrayPointer(m->y);
    atol = N_VGetArrayPointer(m->atol);
    for (i = 0; i < BGL_STATES; i++) {
        x[i] = m->in[i];
        /* bgl's own: the tolerance of each variable's scale, a thousandth at least. */
        atol[i] = 1e-3 * m->tolerance * bgl_nominals[i];
    }
    if (CVodeInit(m->cvode, cs_rhs, m->in[BGL_TIME], m->y) != 0 ||
        CVodeSVtolerances(m->cvode, m->tolerance, m->atol) != 0 ||
        CVodeSetUserData(m->cvode, m) != 0 ||
        CVodeSetLinearSolver(m->cvode, m->solver, m->jacobian) != 0 ||
        CVodeSetJacFn(m->cvode, cs_jacobian) != 0 ||
        CVodeSetMaxNumSteps(m->cvode, 1000000) != 0)
        return fail(m, "cannot set up CVODE");
    largest = bgl_max_step > 0 ? bgl_max_step : bgl_input_step(m->in);
    if (largest > 0 && CVodeSetMaxStep(m->cvode, largest) != 0)
        return fail(m, "cannot set up CVODE");
    return fmi2OK;
}

/* The state at t within CVODE's last step, into m->in. */
static void cs_state_at(Instance *m, double t)
{
    int i;
    m->in[BGL_TIME] = t;
    /* Nothing to integrate: the time is all there is. */
    if (BGL_STATES == 0) return;
    CVodeGetDky(m->cvode, t, 0, m->y);
    for (i = 0; i < BGL_STATES; i++) m->in[i] = N_VGetArrayPointer(m->y)[i];
}

/* cs_state_at for bgl_missed_peak. */
static void cs_state_within(void *solver, double t, double *in)
{
    (void)in;
    cs_state_at((Instance *)solver, t);
}

/* The next time after t (to `until`) where a relation in time switches or a table in time
   has a corner: CVODE stops there. */
static double cs_next_time_event(Instance *m, double t, double until)
{
    double crossing[2 * BGL_TIME_RELATIONS + 1], next = until, near = 1e-12 * fmax(1.0, fabs(t));
    int i;
    bgl_crossings(m->in, crossing);
    for (i = 0; i < BGL_TIME_RELATIONS; i++)
        if (crossing[2 * i] > t + near && crossing[2 * i] < next) next = crossing[2 * i];
    return bgl_next_corner(m->in, t, next);
}

/* Whether t is a time event: a corner of a table in time or a relation in time switching.
   The solver starts afresh from one, so that its first step after a corner (a pulse that
   starts there) is not predicted from the history before it. */
static int cs_is_time_event(Instance *m, double t)
{
    double crossing[2 * BGL_TIME_RELATIONS + 1], near = 1e-12 * fmax(1.0, fabs(t));
    int i;
    bgl_crossings(m->in, crossing);
    for (i = 0; i < BGL_TIME_RELATIONS; i++)
        if (fabs(crossing[2 * i] - t) <= near) return 1;
    return bgl_at_corner(m->in, t);
}


EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real now, fmi2Real h, fmi2Boolean no_prior)
{
    Instance *m = (Instance *)c;
    double end = now + h, t = m->in[BGL_TIME];
    double before[BGL_RELATIONS + 1];
    int forced[BGL_RELATIONS + 1], i;
    (void)no_prior;
    if (m->terminated) return fmi2Discard;
    if (!m->cs) return fail(m, "fmi2DoStep is for co-simulation");
    while (t < end - 1e-13 * fmax(1.0, fabs(end))) {
        double stop_at = cs_next_time_event(m, t, end), reached, lo, hi, slope[BGL_SLOPES + 1];
        int flag, changed = 0, crossed, corner = 0;
        bgl_gaps(m->in, before);
        bgl_slopes(m->in, slope);
        /* Without states, one step to the next time event, where relations in time
           alone are looked for as within a solver's step. */
        reached = stop_at;
        flag = 0;
        if (BGL_STATES > 0) {
            CVodeSetStopTime(m->cvode, stop_at);
            flag = CVode(m->cvode, stop_at, m->y, &reached, CV_ONE_STEP);
        }
        if (flag < 0) {
            char message[160];
            snprintf(message, sizeof message, "CVODE failed at t = %.9g (flag %d)", t, flag);
            m->last_time = t;
            return fail(m, message);
        }
        cs_state_at(m, reached);
        for (i = 0; i < BGL_RELATIONS; i++) forced[i] = 0;
        hi = reached;
        crossed = BGL_RELATIONS > 0 && bgl_crossed(m->in);
        /* A gap that peaked within the step may have crossed and come back: then the
           crossing lies before the peak. */
        if (!crossed && BGL_SLOPES > 0)
            crossed = bgl_missed_peak(m, cs_state_within, m->in, t, reached, slope, m->watched, &hi);
        if (crossed) {
            /* A relation crossed within the step: bisect CVODE's interpolant for it. */
            lo = t;
            while (hi - lo > 1e-13 * fmax(1.0, fabs(hi))) {
                double mid = 0.5 * (lo + hi);
                cs_state_at(m, mid);
                if (bgl_crossed(m->in)) hi = mid; else lo = mid;
            }
            cs_state_at(m, lo);
            bgl_gaps(m->in, before);
            cs_state_at(m, hi);
            reached = hi;
            changed = bgl_update_modes(m->in, before, 0);
        } else if (reached >= stop_at && cs_is_time_event(m, reached)) {
            changed = bgl_time_modes(m->in, forced);
            changed += bgl_update_modes(m->in, before, forced);
            corner = 1;
        }
        t = reached;
        if (changed || corner) {
            if (bgl_stopped(m->in)) {
                m->terminated = 1;
                m->last_time = t;
                return fmi2Discard;
            }
            if (BGL_STATES > 0) CVodeReInit(m->cvode, t, m->y);
        }
    }
    /* The state at the communication point itself (CVODE's vector holds it). */
    for (i = 0; i < BGL_STATES; i++) m->in[i] = N_VGetArrayPointer(m->y)[i];
    m->in[BGL_TIME] = t;
    m->last_time = t;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return fail((Instance *)c, "no asynchronous steps"); }

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    return n == 0 ? fmi2OK : fail((Instance *)c, "the model has no inputs");
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    return n == 0 ? fmi2OK : fail((Instance *)c, "no output derivatives");
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)c;
    *value = fmi2OK;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *m = (Instance *)c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->last_time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *m = (Instance *)c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = m->terminated;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
"#;
