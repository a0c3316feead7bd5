# Reference values for tests/study/test_r_reference.py: float ties in trial means,
# Cronbach's alpha with Feldt's interval, and the clustered McNemar statistic.
# Run from the repository root:  Rscript tests/study/r/ties_alpha_clustered.R
# (R 4.2.2, psych 2.2.9 from Debian's r-base-core r-cran-psych.)
show <- function(test) cat(sprintf("statistic %.10g  p %.10g\n", test$statistic, test$p.value))

# 8 participants, conditions a and b, 3 trials each: means of three ratings, several
# differences of exactly 1/3 that floating point stores as different doubles
a <- rbind(c(2, 1, 1), c(2, 2, 1), c(3, 3, 2), c(5, 5, 4),
           c(4, 4, 4), c(2, 2, 2), c(1, 1, 1), c(5, 5, 5))
b <- rbind(c(1, 1, 1), c(2, 1, 1), c(3, 2, 2), c(5, 4, 4),
           c(3, 3, 3), c(3, 3, 2), c(3, 2, 2), c(3, 3, 3))
mean_a <- rowMeans(a); mean_b <- rowMeans(b)
cat("## wilcoxon on trial means, ranks of |d| rounded to 7 digits (ties kept)\n")
show(suppressWarnings(wilcox.test(mean_a, mean_b, paired = TRUE, digits.rank = 7)))
cat("## wilcoxon with unrounded ranks (R's default digits.rank = Inf): no ties seen, exact\n")
show(wilcox.test(mean_a, mean_b, paired = TRUE))
cat(sprintf("%.17g ", mean_a - mean_b), "\n")

# Cronbach's alpha of 4 items over 10 participants and Feldt's 95 % interval
items <- cbind(i1 = c(3, 4, 2, 5, 4, 3, 5, 2, 4, 3), i2 = c(3, 5, 2, 4, 4, 3, 5, 3, 4, 2),
               i3 = c(2, 4, 3, 5, 3, 3, 4, 2, 5, 3), i4 = c(4, 4, 2, 5, 5, 2, 5, 3, 4, 3))
suppressPackageStartupMessages(library(psych))
fit <- psych::alpha(items, warnings = FALSE)
raw <- fit$total$raw_alpha
cat(sprintf("## cronbach alpha %.10g\n", raw))
ci <- psych::alpha.ci(raw, n.obs = nrow(items), n.var = ncol(items), p.val = 0.05)
cat(sprintf("## feldt 95%% CI (psych::alpha.ci) %.10g %.10g\n", ci$lower.ci, ci$upper.ci))
cat("## psych::alpha's own feldt row\n"); print(fit$feldt, digits = 10)

# would-repeat answers of 7 participants x 2 trials in conditions a and b (1 = yes),
# paired by trial; Durkalski et al. (2003) clustered McNemar:
# (sum_k (b_k - c_k))^2 / sum_k (b_k - c_k)^2 with b_k, c_k participant k's discordant pairs
yes_a <- rbind(c(1, 1), c(1, 0), c(1, 1), c(0, 0), c(1, 1), c(1, 1), c(0, 1))
yes_b <- rbind(c(0, 0), c(0, 0), c(1, 0), c(1, 0), c(1, 1), c(0, 1), c(0, 0))
b_k <- rowSums(yes_a == 1 & yes_b == 0); c_k <- rowSums(yes_a == 0 & yes_b == 1)
x2 <- sum(b_k - c_k)^2 / sum((b_k - c_k)^2)
cat(sprintf("## clustered mcnemar statistic %.10g  p %.10g\n", x2,
            pchisq(x2, 1, lower.tail = FALSE)))
cat("## mcnemar.test on the 14 trial pairs as if independent\n")
yn <- function(v) factor(v, levels = c(0, 1))
show(mcnemar.test(yn(as.vector(yes_a)), yn(as.vector(yes_b))))
