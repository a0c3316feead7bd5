# Reference values for tests/study/test_r_reference.py: the crafted 12 x 3 study.
# Run from the repository root:  Rscript tests/study/r/crafted_12x3.R
# (R 4.2.2, afex 1.2.1, psych 2.2.9 from Debian's r-base-core r-cran-afex r-cran-psych.)
options(digits = 7)
show <- function(test) cat(sprintf("statistic %.10g  p %.10g\n", test$statistic, test$p.value))
base <- rep(1:4, 3)                       # 12 participants P01..P12
# item "shift": every participant rates b exactly 1 and c exactly 2 above a
shift <- cbind(a = base, b = base + 1, c = base + 2)
cat("## friedman shift\n")
show(friedman.test(shift))
cat("## wilcoxon shift a vs b (paired, two-sided, correct = TRUE)\n")
show(suppressWarnings(wilcox.test(shift[, "a"], shift[, "b"], paired = TRUE, correct = TRUE)))
cat("## wilcoxon shift a vs c\n")
show(suppressWarnings(wilcox.test(shift[, "a"], shift[, "c"], paired = TRUE, correct = TRUE)))

# would-repeat answers, one trial per participant (1 = yes)
repeat_a <- c(1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1)
repeat_b <- c(1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1)
repeat_c <- c(1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 1, 1)
yn <- function(v) factor(v, levels = c(0, 1))
for (pair in list(c("a", "b"), c("a", "c"), c("b", "c"))) {
  x <- get(paste0("repeat_", pair[1])); y <- get(paste0("repeat_", pair[2]))
  cat("## mcnemar", pair, "\n")
  show(mcnemar.test(yn(x), yn(y)))              # correct = TRUE, R's default
  show(mcnemar.test(yn(x), yn(y), correct = FALSE))
}

# item "varied" and a between factor with unequal groups (5 wave, 7 shake)
varied <- cbind(a = c(3, 4, 2, 5, 3, 4, 5, 3, 6, 4, 5, 4),
                b = c(4, 4, 3, 5, 5, 3, 4, 3, 5, 4, 4, 3),
                c = c(5, 6, 4, 6, 5, 4, 4, 5, 5, 3, 4, 4))
group <- c(rep("wave", 5), rep("shake", 7))
long <- data.frame(participant = rep(sprintf("P%02d", 1:12), 3),
                   interaction = rep(group, 3),
                   condition = rep(c("a", "b", "c"), each = 12),
                   rating = as.vector(varied))
suppressPackageStartupMessages(library(afex))
afex_options(check_contrasts = TRUE)
for (ss in c(2, 3)) {
  fit <- suppressMessages(aov_ez("participant", "rating", long, within = "condition",
                between = "interaction", type = ss))
  for (corr in c("none", "GG")) {
    cat("## afex mixed type", ss, "correction", corr, "\n")
    table <- as.data.frame(anova(fit, es = "pes", correction = corr))
    print(format(table, digits = 10))
    # sums of squares of the terms: F x MSE x num Df (afex reports MSE, not SS)
    print(format(table$F * table$MSE * table$`num Df`, digits = 10))
  }
}
